# The Python package's pytest suite (Debian's python3-pytest), one ctest entry per file
# (label python), with the staged package (build/python) on PYTHONPATH. The GIL test times
# two threads against one, so it runs alone (RUN_SERIAL).
execute_process(COMMAND ${INTERCEPT_PYTHON_EXECUTABLE} -c "import pytest"
                RESULT_VARIABLE python_pytest_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT python_pytest_ok EQUAL 0)
  message(WARNING "${INTERCEPT_PYTHON_EXECUTABLE} lacks pytest: the python tests will fail "
                  "(run scripts/deps.sh)")
endif()

set(python_test_env
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
  "INTERCEPT_BIN=$<TARGET_FILE:intercept>"
  "INTERCEPT_BUILD_DIR=${PROJECT_BINARY_DIR}"
  "CMAKE_COMMAND=${CMAKE_COMMAND}"
  "INTERCEPT_PYTHON_INSTALL_DIR=${INTERCEPT_PYTHON_INSTALL_DIR}"
  "INTERCEPT_SHARED_DIR=${INTERCEPT_SHARED_DIR}"
  "PYTHONDONTWRITEBYTECODE=1")

foreach(name api errors gil dask install)
  add_test(NAME python.${name}
           COMMAND ${INTERCEPT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider -rs
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python.${name} PROPERTIES LABELS python TIMEOUT 600
                       ENVIRONMENT "${python_test_env}")
endforeach()
set_tests_properties(python.gil PROPERTIES RUN_SERIAL ON)
