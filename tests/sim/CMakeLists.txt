# Tests of sensvla_sim: unit tests against analytic geometry and decoded
# recordings; the interop test runs node with @mcap/core and skips itself
# without it.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_test(test_sim SOURCES test_sim_kinematics.cpp test_sim_raycast.cpp test_sim_sensors.cpp
    DEPS sensvla_sim LABELS unit)
  sensvla_test(test_sim_operator SOURCES test_sim_operator.cpp DEPS sensvla_sim LABELS unit)
  sensvla_test(test_sim_recording SOURCES test_sim_recording.cpp DEPS sensvla_sim LABELS unit)
  sensvla_test(test_sim_session SOURCES test_sim_session.cpp DEPS sensvla_sim LABELS unit)
  sensvla_test(test_sim_camera_labels SOURCES test_sim_camera_labels.cpp DEPS sensvla_sim LABELS unit)
endif()
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_test(test_sim_interop SOURCES test_sim_interop.cpp DEPS sensvla_sim LABELS interop)
  # The same against the Python mcap / mcap-ros2-support and rosbags readers
  # of the pinned environment (scripts/reference/mcap_read.py, rosbags_read.py).
  sensvla_test(test_sim_py_interop SOURCES test_sim_py_interop.cpp DEPS sensvla_sim LABELS interop)
  sensvla_test(test_sim_cli SOURCES test_sim_cli.cpp DEPS sensvla_io LABELS unit)
  if(TARGET sensvla)
    add_dependencies(test_sim_cli sensvla)
  endif()
endif()
