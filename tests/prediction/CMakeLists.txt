intercept_add_test_suite(intercept_prediction_tests SOURCES
  test_batch_predictor.cpp
  test_drag_model.cpp
  test_integrators.cpp
  test_predictor.cpp
  test_tubes.cpp)
