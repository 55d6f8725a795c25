include(GoogleTest)

# Helpers every suite shares (matchers, statistics, running the CLI); they
# need only prediction, so the prediction suite builds whatever estimation's state.
add_library(intercept_test_support STATIC
  support/src/statistics.cpp
  support/src/run_command.cpp)
target_include_directories(intercept_test_support PUBLIC support/include)
target_link_libraries(intercept_test_support PUBLIC intercept::prediction GTest::gtest)
intercept_target_warnings(intercept_test_support)

# Synthetic measurement tracks (estimation's Measurement) for the estimation suites.
add_library(intercept_test_tracks STATIC support/src/synthetic_track.cpp)
target_link_libraries(intercept_test_tracks PUBLIC intercept_test_support intercept::estimation)
intercept_target_warnings(intercept_test_tracks)

# Where the shared data (recorded tracks) lives; tests skip when it is absent.
set(INTERCEPT_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "The shared/ folder beside the clone (recorded tracks); tests skip when absent")

# intercept_add_test_suite(<name> SOURCES ... [LIBS ...] [LABEL label]): one GoogleTest
# executable per module; its tests get the label `unit` unless another is given (`campaign`:
# statistical campaigns of thousands of episodes, run by the normal suite only).
function(intercept_add_test_suite name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE intercept_test_support GTest::gtest_main ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    INTERCEPT_SHARED_DIR="${INTERCEPT_SHARED_DIR}"
    INTERCEPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  intercept_target_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${ARG_LABEL})
endfunction()

add_subdirectory(prediction)
add_subdirectory(estimation)
add_subdirectory(detection)
add_subdirectory(planning)
add_subdirectory(sim)
add_subdirectory(integration)
if(INTERCEPT_BUILD_TOOLS)
  add_subdirectory(cli)
  # The notebooks import the Python package: none with INTERCEPT_WITH_PYTHON=OFF.
  if(NOT INTERCEPT_WITH_PYTHON STREQUAL "OFF")
    add_subdirectory(notebooks)  # executed with Debian's python3 (ctest -L notebook)
  endif()
endif()
if(INTERCEPT_HAS_PYTHON)
  add_subdirectory(python)  # the Python package's pytest suite (ctest -L python)
endif()
if(INTERCEPT_HAS_ROS)
  add_subdirectory(ros)
endif()
if(INTERCEPT_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# The installed package works for an outside project: install into a staging
# prefix, configure and build tests/consumer against it, run it.
set(consumer_stage "${PROJECT_BINARY_DIR}/consumer-stage")
add_test(NAME consumer.install
         COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${consumer_stage})
add_test(NAME consumer.configure
         COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -B ${PROJECT_BINARY_DIR}/consumer-build
                 -DCMAKE_PREFIX_PATH=${consumer_stage} -DCMAKE_BUILD_TYPE=Release)
add_test(NAME consumer.build COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR}/consumer-build)
add_test(NAME consumer.run COMMAND ${PROJECT_BINARY_DIR}/consumer-build/intercept_consumer)
set_tests_properties(consumer.install PROPERTIES FIXTURES_SETUP consumer_installed LABELS consumer)
set_tests_properties(consumer.configure PROPERTIES FIXTURES_REQUIRED consumer_installed
                     FIXTURES_SETUP consumer_configured LABELS consumer)
set_tests_properties(consumer.build PROPERTIES FIXTURES_REQUIRED consumer_configured
                     FIXTURES_SETUP consumer_built LABELS consumer)
set_tests_properties(consumer.run PROPERTIES FIXTURES_REQUIRED consumer_built LABELS consumer)
