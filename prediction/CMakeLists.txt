intercept_add_module(prediction SOURCES
  src/ball_parameters.cpp
  src/batch_predictor.cpp
  src/drag_model.cpp
  src/flight_model.cpp
  src/predictor.cpp
  src/unscented_tube.cpp)
target_link_libraries(intercept_prediction PUBLIC Eigen3::Eigen)
# The batch kernel's std::sqrt vectorises only without errno (this one file, not globally).
set_source_files_properties(src/batch_predictor.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
