# sensvla_sim: the wheel-loader world simulator (issue 5). Torch-free; needs
# sensvla_io (MCAP, CDR messages, JPEG) and sensvla_core.
if(NOT SENSVLA_MODEL_ONLY)
  sensvla_library(sensvla_sim
    SOURCES
      heightfield.cpp
      machine.cpp
      operator.cpp
      operator_phases.cpp
      presets.cpp
      recorder.cpp
      scene.cpp
      camera.cpp
      sensors.cpp
      simulator.cpp
      tunnel.cpp
      world.cpp
      world_layer.cpp
      frame_render.cpp
    DEPS sensvla_io sensvla_core Threads::Threads)
endif()
# The ray casters are the simulator's hot loops: -O3, and sqrt without the
# errno branch (no value changes; measured ~4 % faster, docs/benchmarks.md).
if(TARGET sensvla_sim)
  target_compile_options(sensvla_sim PRIVATE -O3 -fno-math-errno)
endif()
