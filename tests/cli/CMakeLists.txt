# End-to-end tests of the sensvla binary, run the way a user runs it.
sensvla_test(test_cli_weights TORCH SOURCES test_cli_weights.cpp DEPS sensvla_core)
add_dependencies(test_cli_weights sensvla)
sensvla_test(test_cli_device TORCH SOURCES test_cli_device.cpp DEPS sensvla_core)
add_dependencies(test_cli_device sensvla)
