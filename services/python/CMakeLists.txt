# The environment core (DDS-free): one closed loop of the in-process harness with the caller as the
# EXTERNAL source, n of them on threads, and the evaluation of any policy on the held-out poses.
spikeservo_library(spikeservo_env
  SOURCES src/servo_env.cpp src/vector_servo_env.cpp src/policy_evaluation.cpp
  PUBLIC_DEPS spikeservo_harness spikeservo_evaluator_core TBB::tbb opencv_imgproc)

spikeservo_unit_test(env_core_test
  SOURCES test/servo_env_test.cpp
  DEPS spikeservo_env spikeservo_test_support)

spikeservo_benchmark(env_bench SOURCES bench/env_bench.cpp DEPS spikeservo_env)

if(SPIKESERVO_BUILD_PYTHON)
  # build/python/spikeservo/: the package (its Python files copied from spikeservo/) and the
  # extension _core, so that PYTHONPATH=build/python imports it.
  set(SPIKESERVO_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/spikeservo)
  pybind11_add_module(spikeservo_python_core MODULE module/spikeservo_module.cpp)
  target_link_libraries(spikeservo_python_core PRIVATE spikeservo_env spikeservo_snn_core)
  set_target_properties(spikeservo_python_core PROPERTIES
    OUTPUT_NAME _core
    LIBRARY_OUTPUT_DIRECTORY ${SPIKESERVO_PYTHON_DIR})
  spikeservo_warnings(spikeservo_python_core)
  set(py_sources __init__.py spaces.py)
  set(py_outputs)
  foreach(f ${py_sources})
    add_custom_command(OUTPUT ${SPIKESERVO_PYTHON_DIR}/${f}
      COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/spikeservo/${f} ${SPIKESERVO_PYTHON_DIR}/${f}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spikeservo/${f})
    list(APPEND py_outputs ${SPIKESERVO_PYTHON_DIR}/${f})
  endforeach()
  add_custom_target(spikeservo_python ALL DEPENDS ${py_outputs} spikeservo_python_core)

  if(SPIKESERVO_BUILD_TESTS)
    # pytest (Debian's python3-pytest) against the built package; -p no:cacheprovider keeps the
    # source tree clean.
    add_test(NAME python_module_test
      COMMAND ${SPIKESERVO_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(python_module_test PROPERTIES
      LABELS unit TIMEOUT 600
      ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_BINARY_DIR}/python;SPIKESERVO_BUILD_DIR=${CMAKE_BINARY_DIR};SPIKESERVO_SOURCE_DIR=${SPIKESERVO_SOURCE_DIR}")
    # The PyTorch policy of examples/python against the C++ (spikeservo-snn replay) and its scripts.
    add_test(NAME python_examples_test
      COMMAND ${SPIKESERVO_PYTHON} -m pytest -q -p no:cacheprovider ${SPIKESERVO_SOURCE_DIR}/examples/python
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(python_examples_test PROPERTIES
      LABELS unit TIMEOUT 600
      ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_BINARY_DIR}/python;SPIKESERVO_BUILD_DIR=${CMAKE_BINARY_DIR}")
    add_dependencies(spikeservo_python spikeservo-snn spikeservo)
  endif()
endif()
