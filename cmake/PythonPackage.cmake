# The Python package in the main build: the extension module needs
# position-independent libraries, which the main build's static libraries
# are not (-fPIE executables), so a sub-build in build/python compiles the
# libraries it needs with -fPIC (ccache keeps that cheap after the first
# time) and links sensvla/_native*.so there. The pytest suite
# (python/tests) runs as the ctest `python_package` against that module and
# the sources in python/, with SENSVLA_PYTHON (the pinned environment).
# `pip install .` builds the same module through scikit-build-core instead
# (pyproject.toml).
include(ExternalProject)
set(SENSVLA_PYTHON_BUILD ${CMAKE_BINARY_DIR}/python)
ExternalProject_Add(sensvla_python
  SOURCE_DIR ${CMAKE_SOURCE_DIR}
  BINARY_DIR ${SENSVLA_PYTHON_BUILD}
  CMAKE_ARGS -G Ninja -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
             -DSENSVLA_PYTHON=${SENSVLA_PYTHON} -DSENSVLA_PYTHON_MODULE=ON
             -DCMAKE_POSITION_INDEPENDENT_CODE=ON -DSENSVLA_BUILD_TESTS=OFF
             -DSENSVLA_BUILD_BENCH=OFF -DSENSVLA_BUILD_FUZZ=OFF -DSENSVLA_SIM_PGO=OFF
             -DSENSVLA_WERROR=${SENSVLA_WERROR}
             -DPython3_EXECUTABLE=${SENSVLA_PYTHON}
  BUILD_COMMAND ${CMAKE_COMMAND} --build ${SENSVLA_PYTHON_BUILD} --target sensvla_native
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  USES_TERMINAL_BUILD OFF)

if(SENSVLA_BUILD_TESTS)
  add_test(NAME python_package
    COMMAND ${CMAKE_COMMAND} -E env
            PYTHONPATH=${CMAKE_SOURCE_DIR}/python:${SENSVLA_PYTHON_BUILD}/python
            ${SENSVLA_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_SOURCE_DIR}/python/tests)
  set_tests_properties(python_package PROPERTIES LABELS unit TIMEOUT 900)
endif()
