intercept_add_module(planning SOURCES
  src/reachability.cpp
  src/reference_tracker.cpp
  src/planner_config.cpp
  src/hover_planner.cpp
  src/cat_mouse_planner.cpp
  src/prediction_planner.cpp
  src/catch_probability_planner.cpp
  src/planner_registry.cpp)
target_link_libraries(intercept_planning PUBLIC intercept::prediction)
