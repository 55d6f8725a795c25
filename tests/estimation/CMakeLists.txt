intercept_add_test_suite(intercept_estimation_tests SOURCES
  test_estimator_interface.cpp
  test_paper_queue.cpp
  test_kalman_filters.cpp
  test_ukf_drag.cpp
  test_trajectory_fit.cpp
  test_window_fit_estimators.cpp
  test_smoother.cpp
  test_track_io.cpp
  test_segmentation.cpp
  test_recorded_tracks.cpp
  test_evaluation.cpp
  test_online_evaluation.cpp
  test_bad_input.cpp
  test_filter_robustness.cpp
  test_flight_recovery.cpp
  test_flight_plausibility.cpp
  test_flight_prior.cpp
  LIBS intercept_test_tracks)
