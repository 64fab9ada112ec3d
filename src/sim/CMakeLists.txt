# sensvla_sim: the wheel-loader world simulator (issue 5). Torch-free; needs
# sensvla_io (MCAP, CDR messages, JPEG) and sensvla_core.
set(SENSVLA_SIM_SOURCES
  heightfield.cpp
  machine.cpp
  operator.cpp
  operator_phases.cpp
  presets.cpp
  recorder.cpp
  scene.cpp
  camera.cpp
  sensors.cpp
  session.cpp
  simulator.cpp
  tunnel.cpp
  world.cpp
  world_layer.cpp
  frame_render.cpp)
list(TRANSFORM SENSVLA_SIM_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
# The ray casters are the simulator's hot loops: -O3, and sqrt without the
# errno branch (no value changes; measured ~4 % faster, docs/benchmarks.md).
set(SENSVLA_SIM_OPTIONS -O3 -fno-math-errno)

if(NOT SENSVLA_MODEL_ONLY)
  sensvla_library(sensvla_sim SOURCES ${SENSVLA_SIM_SOURCES} DEPS sensvla_io sensvla_core Threads::Threads)
  target_compile_options(sensvla_sim PRIVATE ${SENSVLA_SIM_OPTIONS})
  # Profile-guided optimisation (docs/sim.md, "Profile-guided build"): an
  # instrumented twin of the library runs a short training sequence and GCC
  # compiles this one with its counts. Same recordings, bit for bit. Off
  # for sanitizer and Debug builds and for compilers other than GCC 11 or
  # later (whose -dumpdir / -dumpbase this relies on).
  if(SENSVLA_SIM_PGO AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 11
     AND NOT SENSVLA_ASAN AND NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
    # Both builds of a source name their auxiliary files after one path
    # (-dumpdir, -dumpbase): the twin writes pgo_profiles/<name>.gcda there
    # and this build reads it, and GCC's ids for file-local functions
    # (lambdas, statics), which mix in that path, agree.
    set(SENSVLA_SIM_PROFILES ${CMAKE_CURRENT_BINARY_DIR}/pgo_profiles)
    file(MAKE_DIRECTORY ${SENSVLA_SIM_PROFILES})
    function(sensvla_sim_profile_names)
      foreach(source ${SENSVLA_SIM_SOURCES})
        get_filename_component(name ${source} NAME)
        set_property(SOURCE ${source} APPEND PROPERTY COMPILE_OPTIONS -dumpdir ${SENSVLA_SIM_PROFILES}/ -dumpbase ${name})
      endforeach()
    endfunction()
    sensvla_sim_profile_names()
    add_subdirectory(pgo)
    set(stamp ${SENSVLA_SIM_PROFILES}/trained.stamp)
    add_custom_command(OUTPUT ${stamp}
      COMMAND ${CMAKE_COMMAND} -DTRAINER=$<TARGET_FILE:sensvla_sim_pgo_train>
              -DRUN=${CMAKE_CURRENT_BINARY_DIR}/pgo_run -DPROFILES=${SENSVLA_SIM_PROFILES}
              -P ${CMAKE_CURRENT_SOURCE_DIR}/pgo/train_profile.cmake
      COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
      DEPENDS sensvla_sim_pgo_train ${CMAKE_CURRENT_SOURCE_DIR}/pgo/train_profile.cmake
      COMMENT "Training the simulator's profile (profile-guided build)"
      VERBATIM)
    set_property(SOURCE ${SENSVLA_SIM_SOURCES} APPEND PROPERTY OBJECT_DEPENDS ${stamp})
    # A missing or stale profile is a warning, never a failed build: the
    # library then compiles as it would without one.
    target_compile_options(sensvla_sim PRIVATE -fprofile-use -fprofile-partial-training
                           -Wno-error=missing-profile -Wno-error=coverage-mismatch)
    target_compile_definitions(sensvla_sim PRIVATE SENSVLA_SIM_PROFILE_GUIDED)
  endif()
endif()
