cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's CMake config on Debian 12 pulls VTK, whose targets want MPI::MPI_C.
project(intercept VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Estimate, predict and intercept a thrown ball seen by a UAV depth camera")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(InterceptHelpers)

option(INTERCEPT_BUILD_TESTS "Build the GoogleTest suites" ${PROJECT_IS_TOP_LEVEL})
option(INTERCEPT_BUILD_TOOLS "Build the intercept command-line tool and benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(INTERCEPT_BUILD_BENCH "Build the Google Benchmark binary (needs INTERCEPT_BUILD_TOOLS)"
       ${INTERCEPT_BUILD_TOOLS})
option(INTERCEPT_WARNINGS_AS_ERRORS "Treat warnings in intercept's own code as errors" ${PROJECT_IS_TOP_LEVEL})
set(INTERCEPT_SANITIZE "" CACHE STRING
    "Sanitizers for every intercept target, e.g. address;undefined (clang or GCC); empty: none")
option(INTERCEPT_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)
set(INTERCEPT_WITH_PYTHON "AUTO" CACHE STRING
    "The Python package (python/): AUTO builds it when Debian's pybind11 and /usr/bin/python3 are found, ON requires them, OFF skips it (needs INTERCEPT_BUILD_TOOLS)")
set_property(CACHE INTERCEPT_WITH_PYTHON PROPERTY STRINGS AUTO ON OFF)
set(INTERCEPT_WITH_ROS AUTO CACHE STRING
    "The ROS 1 module ros/ (bags, intercept_node): AUTO (when Debian's ROS packages are found), ON, OFF")
set_property(CACHE INTERCEPT_WITH_ROS PROPERTY STRINGS AUTO ON OFF)

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
  set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/lib")
  set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/lib")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_subdirectory(prediction)
add_subdirectory(estimation)  # and estimation/detection
add_subdirectory(planning)
add_subdirectory(sim)
add_subdirectory(ros)  # optional: sets INTERCEPT_HAS_ROS
set(INTERCEPT_HAS_ESTIMATION ON)
set(INTERCEPT_HAS_DETECTION ON)

if(INTERCEPT_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  add_subdirectory(tools)
endif()

# The Python package: the extension calls the command bodies of intercept_cli (tools/).
set(INTERCEPT_HAS_PYTHON OFF)
if(INTERCEPT_BUILD_TOOLS AND NOT INTERCEPT_WITH_PYTHON STREQUAL "OFF")
  add_subdirectory(python)  # sets INTERCEPT_HAS_PYTHON
elseif(INTERCEPT_WITH_PYTHON STREQUAL "ON")
  message(FATAL_ERROR "INTERCEPT_WITH_PYTHON=ON needs INTERCEPT_BUILD_TOOLS=ON")
endif()

if(INTERCEPT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# Package export: find_package(Intercept) gives intercept::<module>.
include(CMakePackageConfigHelpers)
install(EXPORT InterceptTargets
        NAMESPACE intercept::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Intercept)
configure_package_config_file(cmake/InterceptConfig.cmake.in
                              "${PROJECT_BINARY_DIR}/InterceptConfig.cmake"
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Intercept)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/InterceptConfigVersion.cmake"
                                 COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/InterceptConfig.cmake"
              "${PROJECT_BINARY_DIR}/InterceptConfigVersion.cmake"
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Intercept)
