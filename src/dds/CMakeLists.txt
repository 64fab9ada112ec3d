# sensvla_dds: ROS 2's wire over DDS (SPEC §11, docs/dds.md) on eProsima
# Fast DDS 2.9 (Debian libfastrtps-dev): participant, writers and readers of
# serialized ROS 2 messages with the topic table's QoS, payload checks, the
# recording player behind `sensvla bridge --mcap`, the recorder behind
# `sensvla record`, and the runtime's status and path as ROS 2 messages
# (sensvla_runtime is torch-free). Torch-free sources. Fast DDS headers are included by
# participant.cpp only; the public headers carry none (pimpl).
if(NOT SENSVLA_MODEL_ONLY)
  find_package(fastrtps REQUIRED)
  sensvla_library(sensvla_dds
    SOURCES
      topics.cpp
      payload.cpp
      participant.cpp
      player.cpp
      recorder.cpp
      stop_signal.cpp
      runtime_topics.cpp
    DEPS sensvla_io sensvla_runtime Threads::Threads)
  target_link_libraries(sensvla_dds PRIVATE fastrtps)
endif()
