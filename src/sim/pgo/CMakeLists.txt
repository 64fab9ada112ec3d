# The instrumented twin of sensvla_sim and its training run (see
# ../CMakeLists.txt). Its own directory: source properties are per
# directory, so the twin's objects do not wait for the profile they make;
# the same auxiliary names are set here as there.
sensvla_sim_profile_names()
sensvla_library(sensvla_sim_instrumented SOURCES ${SENSVLA_SIM_SOURCES}
                DEPS sensvla_io sensvla_core Threads::Threads)
# Counted without atomics: the training run is one thread.
target_compile_options(sensvla_sim_instrumented PRIVATE ${SENSVLA_SIM_OPTIONS} -fprofile-generate
                       -fprofile-update=single)
# The same macros as the library it trains (the profile must match its code).
target_compile_definitions(sensvla_sim_instrumented PRIVATE SENSVLA_SIM_PROFILE_GUIDED)
add_executable(sensvla_sim_pgo_train train.cpp)
target_link_libraries(sensvla_sim_pgo_train PRIVATE sensvla_sim_instrumented)
target_link_options(sensvla_sim_pgo_train PRIVATE -fprofile-generate)
sensvla_warnings(sensvla_sim_pgo_train)
