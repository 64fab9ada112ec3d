# Tests of sensvla_dds (docs/dds.md). Everything on the wire runs over
# loopback only (127.0.0.1, no multicast), bounded in time, each test on a
# DDS domain of its own (dds_test_util.h), so ctest -j runs them side by side.
if(NOT SENSVLA_MODEL_ONLY)
  # No wire: names, the topic table, the payload check fuzzed with the
  # fuzz_cdr corpus, the header restamp.
  sensvla_test(test_dds_payload SOURCES test_dds_payload.cpp DEPS sensvla_dds LABELS unit)
  # Fast DDS to Fast DDS over the loopback wire.
  sensvla_test(test_dds_wire SOURCES test_dds_wire.cpp DEPS sensvla_dds Threads::Threads LABELS unit)
  # `sensvla bridge --mcap` + `sensvla record`, as a user runs them.
  sensvla_test(test_dds_cli SOURCES test_dds_cli.cpp DEPS sensvla_dds LABELS unit)
  if(TARGET sensvla)
    add_dependencies(test_dds_cli sensvla)
  endif()
  # The node's outputs (status, path, command) recorded live and decoded by
  # the Python mcap + mcap-ros2-support readers; the status and path
  # conversions by hand.
  sensvla_test(test_dds_record_interop SOURCES test_dds_record_interop.cpp DEPS sensvla_dds Threads::Threads
    LABELS interop)
  # Interop with an independent implementation: Cyclone DDS C (Debian
  # cyclonedds-dev) with the ROS 2 types of ros2_types.idl compiled by idlc
  # (cyclonedds-tools) at build time.
  find_package(CycloneDDS QUIET)
  if(CycloneDDS_FOUND)
    idlc_generate(TARGET sensvla_test_ros2_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/ros2_types.idl
                  DEFAULT_EXTENSIBILITY final)
    sensvla_test(test_dds_cyclone SOURCES test_dds_cyclone.cpp
      DEPS sensvla_dds sensvla_test_ros2_idl CycloneDDS::ddsc Threads::Threads LABELS interop)
  else()
    message(STATUS "Cyclone DDS not found: the DDS interop test (test_dds_cyclone) is not built")
  endif()
endif()
