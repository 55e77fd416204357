cmake_minimum_required(VERSION 3.25)
project(retrace VERSION 0.1.0 DESCRIPTION "Visual teach-and-repeat navigation for small drones" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RETRACE_BUILD_TESTS "Build the unit and integration tests" ON)
option(RETRACE_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(RETRACE_BUILD_APPS "Build the retrace command-line tool" ON)
option(RETRACE_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(RETRACE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RETRACE_FUZZ "Build the libFuzzer targets (needs clang; implies the sanitizers)" OFF)
# Real image sets for tests and benchmarks (never copied into the repo).
if(DEFINED ENV{RETRACE_SHARED_DATA})
  set(_retrace_data_default "$ENV{RETRACE_SHARED_DATA}")
else()
  set(_retrace_data_default "${PROJECT_SOURCE_DIR}/../shared/data")
endif()
set(RETRACE_SHARED_DATA "${_retrace_data_default}" CACHE PATH "Folder of the real image data sets")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(RetraceTargets)
include(RetraceRos)
# The ROS 1 adapter (ros/): on when Debian's ROS packages are found, so the
# library builds and tests without ROS installed.
option(RETRACE_ROS "Build the ROS 1 node, the simulator node and bag import" ${RETRACE_ROS_AVAILABLE})
if(RETRACE_ROS AND NOT RETRACE_ROS_AVAILABLE)
  message(FATAL_ERROR "RETRACE_ROS is on but ROS 1 was not found; install it with\n"
    "  apt-get install ros-core-dev libcv-bridge-dev libimage-transport-dev python3-roslaunch\n"
    "or configure with -DRETRACE_ROS=OFF")
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d videoio)
find_package(hwy REQUIRED)
# libjpeg-turbo's TurboJPEG for thumbnails: the library does not load
# OpenCV's imgcodecs (include/retrace/core/jpeg.h says why).
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET GLOBAL libturbojpeg)
# xxHash's XXH3 checksums every route record (docs/modules.md, route file).
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET GLOBAL libxxhash)
# FFmpeg's H.264 encoder and RTP muxer: the simulated vehicle's video
# downlink (src/sim_vehicle). OpenCV's videoio already links these.
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET GLOBAL libavcodec libavformat libavutil)

if(RETRACE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(src)
if(RETRACE_ROS)
  add_subdirectory(ros)
endif()

if(RETRACE_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(RETRACE_FUZZ)
  add_subdirectory(fuzz)
endif()
if(RETRACE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(RetraceInstall)

if(RETRACE_BUILD_TESTS AND NOT RETRACE_SANITIZE)
  # The sanitizer build's flags would not carry into a plain downstream build.
  add_test(NAME find_package_downstream
    COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DWORK=${PROJECT_BINARY_DIR}/find_package_test
      -DSOURCE=${PROJECT_SOURCE_DIR}/tests/find_package -P ${PROJECT_SOURCE_DIR}/tests/find_package/run.cmake)
endif()
