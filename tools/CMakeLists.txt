# The `intercept` command-line tool.
add_executable(intercept
  intercept/main.cpp
  intercept/cli_common.cpp
  intercept/cmd_list.cpp
  intercept/cmd_predict.cpp
  intercept/cmd_fit.cpp
  intercept/cmd_evaluate.cpp)
target_link_libraries(intercept PRIVATE intercept::prediction intercept::estimation
                                        CLI11::CLI11 nlohmann_json::nlohmann_json)
intercept_target_warnings(intercept)
install(TARGETS intercept RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Google Benchmark binary: build/bin/intercept_bench.
find_package(benchmark REQUIRED)
add_executable(intercept_bench
  bench/bench_prediction.cpp
  bench/bench_filters.cpp
  bench/bench_ceres.cpp)
target_link_libraries(intercept_bench PRIVATE intercept::prediction intercept::estimation
                                              benchmark::benchmark_main)
intercept_target_warnings(intercept_bench)
