# Command-line contract tests: run build/bin/intercept and check exit codes and output.
intercept_add_test_suite(intercept_cli_tests SOURCES test_cli.cpp test_cli_tracks.cpp
  test_cli_detect.cpp
  test_cli_campaign.cpp
  test_cli_study.cpp
  test_cli_bad_input.cpp
  test_cli_fit.cpp
  test_cli_prior.cpp
  test_cli_bag.cpp
  LIBS intercept_test_tracks intercept::detection)
target_compile_definitions(intercept_cli_tests PRIVATE
  INTERCEPT_CLI="$<TARGET_FILE:intercept>"
  INTERCEPT_CLI_SCRATCH_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(intercept_cli_tests intercept)
if(INTERCEPT_HAS_ROS)
  target_compile_definitions(intercept_cli_tests PRIVATE INTERCEPT_HAS_ROS)
endif()
