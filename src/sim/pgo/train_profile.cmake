# cmake -DTRAINER=<exe> -DRUN=<scratch dir> -DPROFILES=<profile dir> -P train_profile.cmake
#
# Runs the training sequence; the instrumented library writes one .gcda per
# translation unit into PROFILES, where the optimised compile reads it. Old
# counts are removed first (GCC would add to them) and the run must leave
# a profile behind.
file(GLOB old "${PROFILES}/*.gcda")
if(old)
  file(REMOVE ${old})
endif()
file(REMOVE_RECURSE "${RUN}")
execute_process(COMMAND "${TRAINER}" "${RUN}" RESULT_VARIABLE result)
file(REMOVE_RECURSE "${RUN}")
if(NOT result EQUAL 0)
  message(FATAL_ERROR "the simulator's training run failed (${result})")
endif()
file(GLOB profiles "${PROFILES}/*.gcda")
if(NOT profiles)
  message(FATAL_ERROR "the training run wrote no profiles into ${PROFILES}")
endif()
