# The notebooks (notebooks/*.ipynb) run top to bottom as tests: nbconvert --execute with Debian's
# Python and the packages scripts/deps.sh installs. Each notebook's last cell asserts its headline
# numbers, so a regression fails the suite. Executed notebooks and their figures land in
# build/notebooks/ (figures/ holds the PNGs the README shows, copied to docs/). The notebooks
# `import intercept` (python/): they need the Python package (INTERCEPT_WITH_PYTHON).
set(INTERCEPT_NOTEBOOK_PYTHON "/usr/bin/python3" CACHE FILEPATH
    "Python that executes the notebooks (needs nbconvert, ipykernel, matplotlib, numpy, pandas)")
execute_process(
  COMMAND ${INTERCEPT_NOTEBOOK_PYTHON} -c "import nbconvert, ipykernel, matplotlib, numpy, pandas"
  RESULT_VARIABLE notebook_python_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT notebook_python_ok EQUAL 0)
  message(WARNING "${INTERCEPT_NOTEBOOK_PYTHON} lacks nbconvert/ipykernel/matplotlib/numpy/pandas: "
                  "the notebook tests will fail (run scripts/deps.sh)")
endif()

if(NOT INTERCEPT_HAS_PYTHON)
  message(WARNING "the Python package is not built (pybind11-dev or python3-dev missing): the "
                  "notebook tests will fail (run scripts/deps.sh)")
endif()

set(notebook_dir "${PROJECT_SOURCE_DIR}/notebooks")
set(notebook_out "${PROJECT_BINARY_DIR}/notebooks")
set(tracks_dir "${INTERCEPT_SHARED_DIR}/data/tracks/pam-o80")

# intercept_add_notebook_test(<name> [REQUIRES path...]): ctest notebook.<name>; skipped (exit 77)
# when a REQUIRES path is absent.
function(intercept_add_notebook_test name)
  cmake_parse_arguments(ARG "" "" "REQUIRES" ${ARGN})
  set(requires "")
  foreach(path IN LISTS ARG_REQUIRES)
    list(APPEND requires --requires "${path}")
  endforeach()
  add_test(NAME notebook.${name}
           COMMAND ${INTERCEPT_NOTEBOOK_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_notebook.py
                   ${notebook_dir}/${name}.ipynb --python ${INTERCEPT_NOTEBOOK_PYTHON}
                   --output-dir ${notebook_out} ${requires}
           WORKING_DIRECTORY ${notebook_dir})
  set_tests_properties(notebook.${name} PROPERTIES
    LABELS notebook
    TIMEOUT 900
    SKIP_RETURN_CODE 77
    ENVIRONMENT "INTERCEPT_BIN=$<TARGET_FILE:intercept>;PYTHONPATH=${PROJECT_BINARY_DIR}/python;INTERCEPT_SHARED_DIR=${INTERCEPT_SHARED_DIR};INTERCEPT_FIGURE_DIR=${notebook_out}/figures;INTERCEPT_WORK_DIR=${notebook_out}/work/${name};PYTHONDONTWRITEBYTECODE=1;PYDEVD_DISABLE_FILE_VALIDATION=1")
endfunction()

intercept_add_notebook_test(01_estimator_comparison)
intercept_add_notebook_test(02_paper_scenarios)
intercept_add_notebook_test(03_recorded_tracks REQUIRES ${tracks_dir})
intercept_add_notebook_test(04_python_api)

# Committed notebooks carry no outputs or execution counts (scripts/strip_notebooks.py strips them).
add_test(NAME notebook.stripped
         COMMAND ${INTERCEPT_NOTEBOOK_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/strip_notebooks.py
                 --check)
set_tests_properties(notebook.stripped PROPERTIES LABELS notebook)
