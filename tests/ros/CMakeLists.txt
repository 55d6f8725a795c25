# The ROS module (built only with INTERCEPT_WITH_ROS and Debian's ROS packages): the bag reader
# on bags written here, the sim's episodes round-tripped through bags, and intercept_node on a
# private roscore (loopback only).
add_library(intercept_test_bags STATIC bag_fixtures.cpp)
target_link_libraries(intercept_test_bags PUBLIC intercept::ros intercept::sim)
intercept_target_warnings(intercept_test_bags)

intercept_add_test_suite(intercept_ros_tests SOURCES test_bag_reader.cpp test_bag_round_trip.cpp
  LIBS intercept_test_bags intercept::ros intercept::sim)
target_compile_definitions(intercept_ros_tests PRIVATE INTERCEPT_CLI="$<TARGET_FILE:intercept>")
add_dependencies(intercept_ros_tests intercept)

# The node on a private roscore (loopback, a free port): about 20 s; label ros_node.
intercept_add_test_suite(intercept_ros_node_tests SOURCES test_node.cpp LABEL ros_node
  LIBS intercept::ros)
target_compile_definitions(intercept_ros_node_tests PRIVATE
  INTERCEPT_CLI="$<TARGET_FILE:intercept>" INTERCEPT_NODE="$<TARGET_FILE:intercept_node>")
add_dependencies(intercept_ros_node_tests intercept intercept_node)
