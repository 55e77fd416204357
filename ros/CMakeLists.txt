# The ROS 1 adapter: thin nodes over the public API. No ROS include
# outside this folder; bag_import.h is ROS-free for the CLI.
find_package(nlohmann_json 3 REQUIRED)

# ROS-free and C++20: the node's parameters made into NavigatorOptions
# (the navigator itself is the library's, retrace::navigator).
add_library(retrace_ros_navigator STATIC src/navigator_tuning.cc)
target_include_directories(retrace_ros_navigator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(retrace_ros_navigator PUBLIC retrace::navigator PRIVATE retrace_build_settings)

add_library(retrace_ros_conversions STATIC src/conversions.cc)
target_include_directories(retrace_ros_conversions PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(retrace_ros_conversions PUBLIC retrace_ros_deps retrace::core PRIVATE opencv_imgcodecs
  retrace_build_settings)

# The bag is read by C++17 code (ROS headers) and turned into a route by
# C++20 code (retrace headers); bag_reader.h is the seam.
add_library(retrace_ros_bag_reader STATIC src/bag_reader.cc)
target_include_directories(retrace_ros_bag_reader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(retrace_ros_bag_reader PUBLIC opencv_core PRIVATE retrace_ros_conversions retrace::core
  opencv_imgproc retrace_build_settings)
add_library(retrace_ros_bag STATIC src/bag_import.cc)
target_include_directories(retrace_ros_bag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(retrace_ros_bag PUBLIC retrace::navigator PRIVATE retrace_ros_bag_reader retrace_build_settings)

add_executable(retrace_node src/retrace_node_main.cc src/retrace_node.cc)
target_link_libraries(retrace_node PRIVATE retrace_ros_navigator retrace_ros_conversions
  nlohmann_json::nlohmann_json opencv_imgproc retrace_build_settings)

add_executable(retrace_sim_node src/sim_node_main.cc)
target_link_libraries(retrace_sim_node PRIVATE retrace::sim retrace_ros_conversions retrace_build_settings)

# See cmake/RetraceRos.cmake: ROS 1 headers do not compile as C++20.
set(ros_facing retrace_ros_conversions retrace_ros_bag_reader retrace_node retrace_sim_node)
if(RETRACE_BUILD_TESTS)
  list(APPEND ros_facing ros_navigator_test ros_conversions_test)  # their headers promise C++17
endif()
if(RETRACE_BUILD_TESTS AND RETRACE_BUILD_APPS)
  list(APPEND ros_facing ros_graph_test)
endif()

# The build folder is a ROS package too (package.xml beside the nodes), so
# ROS_PACKAGE_PATH=build/ros roslaunch ros/launch/... finds them.
configure_file(package.xml ${CMAKE_CURRENT_BINARY_DIR}/package.xml COPYONLY)

# The catkin layout: nodes in lib/<package>/, so `rosrun retrace retrace_node`
# finds them beside share/retrace/package.xml.
install(TARGETS retrace_node retrace_sim_node RUNTIME DESTINATION lib/retrace)
install(FILES package.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/retrace)
install(DIRECTORY launch DESTINATION ${CMAKE_INSTALL_DATADIR}/retrace)

if(RETRACE_BUILD_TESTS)
  # ctest names start "ros.": `ctest -R '^ros\.'` runs them all.
  retrace_add_test(ros_navigator_test PREFIX "ros." SOURCES src/navigator_tuning_test.cc
    DEPS retrace_ros_navigator)
  retrace_add_test(ros_conversions_test PREFIX "ros." SOURCES src/conversions_test.cc
    DEPS retrace_ros_conversions opencv_imgcodecs)
  find_program(RETRACE_ROSLAUNCH roslaunch)
  if(RETRACE_ROSLAUNCH)
    add_test(NAME ros.launch_files
      COMMAND ${CMAKE_COMMAND} -DROSLAUNCH=${RETRACE_ROSLAUNCH} -DLAUNCH_DIR=${CMAKE_CURRENT_SOURCE_DIR}/launch
        -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/test/launch_files_test.cmake)
    set_tests_properties(ros.launch_files PROPERTIES ENVIRONMENT "ROS_PACKAGE_PATH=${CMAKE_CURRENT_BINARY_DIR}")
  endif()
  if(RETRACE_BUILD_APPS)
  retrace_add_test(ros_graph_test PREFIX "ros." SOURCES test/ros_graph_test.cc test/ros_test_support.cc
    DEPS retrace_ros_conversions retrace::sim nlohmann_json::nlohmann_json)
  target_compile_definitions(ros_graph_test PRIVATE
    RETRACE_NODE="$<TARGET_FILE:retrace_node>" RETRACE_SIM_NODE="$<TARGET_FILE:retrace_sim_node>"
    RETRACE_ROSMASTER="${RETRACE_ROSMASTER}")
  add_dependencies(ros_graph_test retrace_node retrace_sim_node)
  # The test drives the CLI for what its C++17 code cannot include.
  target_compile_definitions(ros_graph_test PRIVATE RETRACE_CLI="$<TARGET_FILE:retrace_cli>")
  add_dependencies(ros_graph_test retrace_cli)
  endif()
endif()

set_target_properties(${ros_facing} PROPERTIES CXX_STANDARD 17)
