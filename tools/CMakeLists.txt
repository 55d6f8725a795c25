# The `intercept` command line as a library (the executable, fuzz targets and
# tests call intercept::cli::run), and the executable itself.
add_library(intercept_cli STATIC
  intercept/cli_app.cpp
  intercept/cli_common.cpp
  intercept/cmd_list.cpp
  intercept/cmd_predict.cpp
  intercept/cmd_fit.cpp
  intercept/cmd_evaluate.cpp
  intercept/cmd_detect.cpp
  intercept/cmd_scenario.cpp
  intercept/cmd_compare.cpp
  intercept/cmd_study.cpp
  intercept/cmd_bag.cpp)
target_include_directories(intercept_cli PUBLIC intercept)
# PIC: the Python extension (python/) links it into a shared module.
set_target_properties(intercept_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(intercept_cli PUBLIC intercept::prediction intercept::estimation
                                           intercept::detection intercept::planning intercept::sim
                                           CLI11::CLI11 nlohmann_json::nlohmann_json)
intercept_target_warnings(intercept_cli)
if(INTERCEPT_HAS_ROS)  # `bag` and `scenario --bag`; without it they exit 2
  target_link_libraries(intercept_cli PUBLIC intercept::ros)
  target_compile_definitions(intercept_cli PRIVATE INTERCEPT_HAS_ROS)
endif()

add_executable(intercept intercept/main.cpp)
target_link_libraries(intercept PRIVATE intercept_cli)
intercept_target_warnings(intercept)
install(TARGETS intercept RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Google Benchmark binary: build/bin/intercept_bench (not in the sanitizer tree: speed there means nothing).
if(NOT INTERCEPT_BUILD_BENCH)
  return()
endif()
find_package(benchmark REQUIRED)
add_executable(intercept_bench
  bench/bench_prediction.cpp
  bench/bench_filters.cpp
  bench/bench_ceres.cpp
  bench/bench_detection.cpp
  bench/bench_planning.cpp
  bench/bench_episode.cpp
  bench/bench_synthetic_flight.cpp)
target_link_libraries(intercept_bench PRIVATE intercept::prediction intercept::estimation
                                              intercept::detection intercept::planning intercept::sim
                                              benchmark::benchmark_main)
intercept_target_warnings(intercept_bench)
