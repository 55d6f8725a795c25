# The `intercept` Python package: the pybind11 extension intercept._core (this
# folder's src/) and the pure-Python layer (intercept/), staged together in
# build/python/intercept so that PYTHONPATH=build/python imports it, and
# installed into the Debian Python's package folder under the install prefix.
#
# INTERCEPT_WITH_PYTHON (top-level CMakeLists): AUTO builds it when Debian's
# pybind11 (pybind11-dev) and /usr/bin/python3 with its headers are found; ON
# fails without them.

set(intercept_python_required "")
if(INTERCEPT_WITH_PYTHON STREQUAL "ON")
  set(intercept_python_required REQUIRED)
endif()

# Debian's interpreter, not the first python3 on PATH (it may be another one).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module ${intercept_python_required})
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG ${intercept_python_required})
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "intercept: Python package off (needs pybind11-dev and /usr/bin/python3; "
                 "scripts/deps.sh installs them)")
  return()
endif()
message(STATUS "intercept: Python package with ${Python_EXECUTABLE} ${Python_VERSION}, "
               "pybind11 ${pybind11_VERSION}")

set(intercept_python_stage "${PROJECT_BINARY_DIR}/python/intercept")
# NO_EXTRAS: no LTO (the library code it calls is in the non-LTO static libraries, so LTO
# would only slow the link) and no stripping.
pybind11_add_module(intercept_python MODULE NO_EXTRAS src/intercept_python.cpp)
target_link_libraries(intercept_python PRIVATE intercept_cli)
set_target_properties(intercept_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY "${intercept_python_stage}")
intercept_target_warnings(intercept_python)

# The pure-Python files, copied next to the extension (re-copied when they change).
set(intercept_python_sources __init__.py _cli.py dask.py)
foreach(file IN LISTS intercept_python_sources)
  configure_file(intercept/${file} "${intercept_python_stage}/${file}" COPYONLY)
endforeach()

# Debian's layout: /usr -> lib/python3/dist-packages; other prefixes (/usr/local, a
# staging folder) -> lib/python3.X/dist-packages, which Debian's python3 searches
# under /usr/local.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(intercept_python_default_dir "lib/python3/dist-packages")
else()
  set(intercept_python_default_dir
      "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages")
endif()
set(INTERCEPT_PYTHON_INSTALL_DIR "${intercept_python_default_dir}" CACHE STRING
    "Where cmake --install puts the intercept Python package, relative to the prefix")
install(TARGETS intercept_python LIBRARY DESTINATION "${INTERCEPT_PYTHON_INSTALL_DIR}/intercept")
list(TRANSFORM intercept_python_sources PREPEND "intercept/")
install(FILES ${intercept_python_sources} DESTINATION "${INTERCEPT_PYTHON_INSTALL_DIR}/intercept")

set(INTERCEPT_HAS_PYTHON ON PARENT_SCOPE)
set(INTERCEPT_PYTHON_EXECUTABLE "${Python_EXECUTABLE}" PARENT_SCOPE)
