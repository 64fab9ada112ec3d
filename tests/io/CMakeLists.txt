# Tests of sensvla_io. Unit tests need nothing but the library; the interop
# tests run node with the pinned @mcap/core / rosmsg2-serialization packages
# and skip themselves when node or third_party/npm/node_modules is missing.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_test(test_io SOURCES test_cdr.cpp test_pointcloud.cpp test_mcap.cpp test_mcap_damage.cpp
    test_image_codec.cpp
    DEPS sensvla_io LABELS unit)
  sensvla_test(test_io_cli SOURCES test_inspect_cli.cpp DEPS sensvla_io LABELS unit)
  sensvla_test(test_io_interop SOURCES test_interop.cpp DEPS sensvla_io LABELS interop)
  # The same against the Python mcap / mcap-ros2-support / rosbags libraries
  # of the pinned environment (scripts/reference/mcap_*.py, rosbags_*.py).
  sensvla_test(test_io_py_interop SOURCES test_py_interop.cpp DEPS sensvla_io LABELS interop)
  # The CLI test runs the binary.
  if(TARGET sensvla)
    add_dependencies(test_io_cli sensvla)
  endif()
endif()
