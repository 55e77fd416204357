# Finds Debian's ROS 1 (Noetic-era) development packages without catkin:
# roscpp through pkg-config, the rest as plain libraries under /usr. Sets
# RETRACE_ROS_AVAILABLE and, when found, the target retrace_ros_deps.
# (Debian's rosbag and image_transport CMake configs pull in ament and a
# Python module the system python may lack, so they are not used.)
set(RETRACE_ROS_AVAILABLE OFF)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(RETRACE_ROSCPP QUIET IMPORTED_TARGET roscpp)
endif()
find_library(RETRACE_CV_BRIDGE_LIBRARY cv_bridge)
find_library(RETRACE_IMAGE_TRANSPORT_LIBRARY image_transport)
find_library(RETRACE_ROSBAG_LIBRARY rosbag)
find_library(RETRACE_ROSBAG_STORAGE_LIBRARY rosbag_storage)
# rosbag's headers log through console_bridge (class_loader).
find_library(RETRACE_CONSOLE_BRIDGE_LIBRARY console_bridge)
find_path(RETRACE_ROS_MSGS_INCLUDE_DIR NAMES geometry_msgs/Twist.h sensor_msgs/Imu.h std_srvs/Trigger.h)
# rosbag includes <pluginlib/class_loader.hpp>, and that its ROS 2-era
# helpers; Debian installs each one folder deeper (/usr/include/X/X/...).
set(RETRACE_ROS_NESTED_INCLUDE_DIRS "")
set(_retrace_nested_found ON)
foreach(_part pluginlib:class_loader.hpp class_loader:multi_library_class_loader.hpp
              rcpputils:shared_library.hpp rcutils:types.h ament_index_cpp:get_package_prefix.hpp)
  string(REPLACE ":" ";" _pair ${_part})
  list(GET _pair 0 _name)
  list(GET _pair 1 _file)
  find_path(RETRACE_ROS_${_name}_INCLUDE_DIR NAMES ${_name}/${_file} PATH_SUFFIXES ${_name})
  if(RETRACE_ROS_${_name}_INCLUDE_DIR)
    list(APPEND RETRACE_ROS_NESTED_INCLUDE_DIRS ${RETRACE_ROS_${_name}_INCLUDE_DIR})
  else()
    set(_retrace_nested_found OFF)
  endif()
endforeach()
find_program(RETRACE_ROSMASTER rosmaster)
if(RETRACE_ROSCPP_FOUND AND RETRACE_CV_BRIDGE_LIBRARY AND RETRACE_IMAGE_TRANSPORT_LIBRARY AND RETRACE_ROSBAG_LIBRARY
   AND RETRACE_ROSBAG_STORAGE_LIBRARY AND RETRACE_CONSOLE_BRIDGE_LIBRARY AND RETRACE_ROS_MSGS_INCLUDE_DIR AND _retrace_nested_found)
  set(RETRACE_ROS_AVAILABLE ON)
  if(NOT TARGET retrace_ros_deps)
    add_library(retrace_ros_deps INTERFACE)
    # ROS headers are not ours to fix: keep their warnings out of -Werror.
    target_include_directories(retrace_ros_deps SYSTEM INTERFACE ${RETRACE_ROSCPP_INCLUDE_DIRS}
      ${RETRACE_ROS_MSGS_INCLUDE_DIR} ${RETRACE_ROS_NESTED_INCLUDE_DIRS})
    # ROS 1 messages use std::allocator<void>::rebind, which C++20 removed:
    # whatever includes a ROS header is compiled as C++17 (retrace's public
    # headers are kept valid C++17 for this reason).
    target_compile_features(retrace_ros_deps INTERFACE cxx_std_17)
    target_link_libraries(retrace_ros_deps INTERFACE PkgConfig::RETRACE_ROSCPP ${RETRACE_CV_BRIDGE_LIBRARY}
      ${RETRACE_IMAGE_TRANSPORT_LIBRARY} ${RETRACE_ROSBAG_LIBRARY} ${RETRACE_ROSBAG_STORAGE_LIBRARY} ${RETRACE_CONSOLE_BRIDGE_LIBRARY})
  endif()
endif()
