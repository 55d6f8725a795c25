intercept_add_test_suite(intercept_planning_tests SOURCES
  test_reachability.cpp
  test_planners.cpp
  test_catch_probability.cpp
  allocation_counter.cpp
  LIBS intercept::planning)
