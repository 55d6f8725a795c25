find_package(Ceres REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

intercept_add_module(estimation SOURCES
  src/measurement.cpp
  src/estimator_config.cpp
  src/estimator_registry.cpp
  src/paper_queue.cpp
  src/kalman_filters.cpp
  src/ukf_drag.cpp
  src/trajectory_fit.cpp
  src/window_fit_estimator.cpp
  src/fixed_lag_smoother.cpp
  src/track_io.cpp
  src/segmentation.cpp
  src/evaluation.cpp
  src/online_evaluation.cpp
  src/flight_prior.cpp
  src/flight_recovery.cpp
  src/flight_plausibility.cpp)
target_link_libraries(intercept_estimation
  PUBLIC intercept::prediction
  PRIVATE Ceres::ceres $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_include_directories(intercept_estimation PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

# The detection target (the only one that sees PCL).
add_subdirectory(detection)
