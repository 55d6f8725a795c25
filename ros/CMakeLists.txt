# The optional ROS 1 module (Debian 12's ROS packages): intercept::ros (bag reader and writer,
# the bag -> track conversion, the node's per-frame pipeline) and the intercept_node executable.
# Nothing depends on it; the core libraries never see a ROS header.
#
# The ROS-free part (point-cloud layout, pose history, bag -> track, pipeline; src/*.cpp) is
# written against the adapter interface of bag_io.hpp; src/ros1/ is the only code that includes
# ROS 1 headers (rosbag, roscpp, the message types). A ROS 2 adapter would replace src/ros1/.
#
# INTERCEPT_WITH_ROS: AUTO (build when the packages are found), ON (they must be), OFF.
# Debian's CMake configs of rosbag run an ament template script with the Python3::Interpreter
# of find_package(Python3): it needs Debian's /usr/bin/python3 (its ament_package module). When
# the caller has not chosen one, Python3_EXECUTABLE is set to /usr/bin/python3 (this directory's
# scope only) before the packages are looked for.
set(INTERCEPT_HAS_ROS OFF PARENT_SCOPE)
string(TOUPPER "${INTERCEPT_WITH_ROS}" with_ros)
if(with_ros STREQUAL "OFF")
  message(STATUS "intercept: ROS module off (INTERCEPT_WITH_ROS=OFF)")
  return()
endif()

if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
set(ros_missing "")
find_path(intercept_rosbag_header rosbag/bag.h)
if(NOT intercept_rosbag_header)
  list(APPEND ros_missing rosbag)
else()
  # The interpreter the packages' config will run must have ament_package (else CMake stops with
  # a FATAL_ERROR inside their config): check it first.
  if(TARGET Python3::Interpreter)
    get_target_property(ros_python Python3::Interpreter IMPORTED_LOCATION)
  else()
    find_package(Python3 COMPONENTS Interpreter QUIET)
    set(ros_python "${Python3_EXECUTABLE}")
  endif()
  execute_process(COMMAND "${ros_python}" -c "import ament_package"
                  RESULT_VARIABLE ros_python_status OUTPUT_QUIET ERROR_QUIET)
  if(NOT ros_python_status EQUAL 0)
    list(APPEND ros_missing "ament_package in ${ros_python} (configure with -DPython3_EXECUTABLE=/usr/bin/python3)")
  else()
    foreach(package rosbag roscpp)
      find_package(${package} QUIET)
      if(NOT ${package}_FOUND)
        list(APPEND ros_missing ${package})
      endif()
    endforeach()
  endif()
endif()
# The message packages' CMake configs want catkin (not packaged for Debian 12); their C++ side is
# headers only, so the headers are looked for directly.
set(ros_message_headers sensor_msgs/PointCloud2.h nav_msgs/Odometry.h nav_msgs/Path.h
    geometry_msgs/PoseStamped.h geometry_msgs/PointStamped.h
    geometry_msgs/PoseWithCovarianceStamped.h tf2_msgs/TFMessage.h std_msgs/Float64.h)
set(ros_message_dirs "")
foreach(header ${ros_message_headers})
  string(MAKE_C_IDENTIFIER "intercept_ros_${header}" variable)
  find_path(${variable} ${header})
  if(${variable})
    list(APPEND ros_message_dirs ${${variable}})
  else()
    list(APPEND ros_missing ${header})
  endif()
endforeach()
if(ros_missing)
  if(with_ros STREQUAL "ON")
    message(FATAL_ERROR "INTERCEPT_WITH_ROS=ON, but not found: ${ros_missing} "
                        "(scripts/deps.sh installs Debian's ROS packages; CMake must run with "
                        "-DPython3_EXECUTABLE=/usr/bin/python3)")
  endif()
  message(STATUS "intercept: ROS module off (not found: ${ros_missing})")
  return()
endif()
list(REMOVE_DUPLICATES ros_message_dirs)
message(STATUS "intercept: ROS module on (rosbag ${rosbag_VERSION}, roscpp ${roscpp_VERSION})")

# ROS 1's generated message headers do not compile as C++20 (they use
# std::allocator<void>::rebind, removed in C++20): the adapter's sources are C++17, in an object
# library that sees only the ROS-free headers it implements (bag_io.hpp and what it includes) and
# so gets no C++20 requirement from the intercept targets.
add_library(intercept_ros1_adapter OBJECT src/ros1/bag_io_ros1.cpp)
set_target_properties(intercept_ros1_adapter PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                                                        POSITION_INDEPENDENT_CODE ON)
function(intercept_ros1_includes target)
  target_include_directories(${target} PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/include
    $<TARGET_PROPERTY:intercept_prediction,INTERFACE_INCLUDE_DIRECTORIES>
    $<TARGET_PROPERTY:intercept_detection,INTERFACE_INCLUDE_DIRECTORIES>)
  target_include_directories(${target} SYSTEM PRIVATE
    $<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>
    ${rosbag_INCLUDE_DIRS} ${roscpp_INCLUDE_DIRS} ${ros_message_dirs})
endfunction()
intercept_ros1_includes(intercept_ros1_adapter)
intercept_target_warnings(intercept_ros1_adapter)

add_library(intercept_ros STATIC
  src/point_cloud.cpp
  src/pose_history.cpp
  src/bag_track.cpp
  src/pipeline.cpp
  src/node_core.cpp
  src/frames.cpp
  $<TARGET_OBJECTS:intercept_ros1_adapter>)
add_library(intercept::ros ALIAS intercept_ros)
# PIC as every intercept library: the Python extension links it through intercept_cli.
set_target_properties(intercept_ros PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(intercept_ros PUBLIC cxx_std_20)
target_include_directories(intercept_ros PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(intercept_ros
  PUBLIC intercept::detection intercept::estimation intercept::planning intercept::prediction
  PRIVATE ${rosbag_LIBRARIES} ${roscpp_LIBRARIES})
intercept_target_warnings(intercept_ros)

# The node: its ROS 1 side is C++17 too (node_core.hpp is its C++17 door to the pipeline).
add_library(intercept_node_ros1 OBJECT src/ros1/intercept_node.cpp)
set_target_properties(intercept_node_ros1 PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
intercept_ros1_includes(intercept_node_ros1)
intercept_target_warnings(intercept_node_ros1)
add_executable(intercept_node $<TARGET_OBJECTS:intercept_node_ros1>)
target_link_libraries(intercept_node PRIVATE intercept::ros ${roscpp_LIBRARIES})
intercept_target_warnings(intercept_node)
install(TARGETS intercept_node RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# As a ROS package for roslaunch (ROS_PACKAGE_PATH=<prefix>/share): share/intercept_ros/ with
# package.xml, the launch file and a copy of the node (roslaunch looks for a node's executable
# inside its package's directory; catkin's lib/<package> needs a catkin workspace).
install(TARGETS intercept_node RUNTIME DESTINATION ${CMAKE_INSTALL_DATADIR}/intercept_ros)
install(FILES package.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/intercept_ros)
install(DIRECTORY launch DESTINATION ${CMAKE_INSTALL_DATADIR}/intercept_ros)

set(INTERCEPT_HAS_ROS ON PARENT_SCOPE)
# Where the tests find ROS's tools (roscore, rosbag) and the ROS libraries' include paths.
set(INTERCEPT_ROS_INCLUDE_DIRS ${rosbag_INCLUDE_DIRS} ${roscpp_INCLUDE_DIRS} ${ros_message_dirs}
    PARENT_SCOPE)
set(INTERCEPT_ROS_LIBRARIES ${rosbag_LIBRARIES} ${roscpp_LIBRARIES} PARENT_SCOPE)
