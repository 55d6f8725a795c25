intercept_add_module(prediction SOURCES
  src/ball_parameters.cpp
  src/drag_model.cpp
  src/flight_model.cpp
  src/predictor.cpp)
target_link_libraries(intercept_prediction PUBLIC Eigen3::Eigen)
