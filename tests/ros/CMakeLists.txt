# The ROS module (built only with INTERCEPT_WITH_ROS and Debian's ROS packages): the bag reader
# on bags written here, the sim's episodes round-tripped through bags, and intercept_node on a
# private roscore (loopback only).
add_library(intercept_test_bags STATIC bag_fixtures.cpp)
target_link_libraries(intercept_test_bags PUBLIC intercept::ros intercept::sim)
intercept_target_warnings(intercept_test_bags)

intercept_add_test_suite(intercept_ros_tests SOURCES test_bag_reader.cpp test_bag_round_trip.cpp
  test_pipeline.cpp
  LIBS intercept_test_bags intercept::ros intercept::sim)
target_compile_definitions(intercept_ros_tests PRIVATE INTERCEPT_CLI="$<TARGET_FILE:intercept>")
add_dependencies(intercept_ros_tests intercept)

# The node on a private roscore (loopback, a free port): about 12 s. RUN_SERIAL: its timing
# check (the node's own processing time per 640x480 cloud) should not share the two cores with
# the rest of the suite; label ros_node.
add_executable(intercept_ros_node_tests test_node.cpp)
target_link_libraries(intercept_ros_node_tests PRIVATE intercept_test_support GTest::gtest_main
                                                       intercept::ros)
target_compile_definitions(intercept_ros_node_tests PRIVATE
  INTERCEPT_CLI="$<TARGET_FILE:intercept>" INTERCEPT_NODE="$<TARGET_FILE:intercept_node>")
intercept_target_warnings(intercept_ros_node_tests)
add_dependencies(intercept_ros_node_tests intercept intercept_node)
gtest_discover_tests(intercept_ros_node_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS ros_node RUN_SERIAL TRUE TIMEOUT 300)
