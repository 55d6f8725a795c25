# Closed-loop scenario campaigns over the sim (the paper's table, accuracy, estimator ranking).
intercept_add_test_suite(intercept_integration_tests SOURCES
  test_scenarios.cpp
  LIBS intercept::sim)
# The pinned ideal world and the real world's statistical must-holds: thousands of episodes each,
# run by the normal suite (scripts/test.sh), not under the sanitizers (label campaign).
intercept_add_test_suite(intercept_campaign_tests SOURCES
  test_ideal_world.cpp
  test_real_world.cpp
  LIBS intercept::sim
  LABEL campaign)
# The reach model against the sim's closed loop: 500 flights to a point at 1 kHz (~10-60 s in
# Release), run by the normal suite, not under the sanitizers (label campaign).
intercept_add_test_suite(intercept_reach_model_tests SOURCES
  test_reach_model.cpp
  LIBS intercept::sim
  LABEL campaign)
