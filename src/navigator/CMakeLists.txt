retrace_add_module(navigator
  SOURCES navigator.cc frame_normalizer.cc velocity_loop.cc ground_velocity_loop.cc
  DEPS retrace::repeat retrace::route retrace::core opencv_core
  PRIVATE_DEPS opencv_imgproc)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(navigator_test
    SOURCES navigator_test.cc frame_normalizer_test.cc velocity_loop_test.cc ground_velocity_loop_test.cc
      ../testing/test_data.cc ../testing/synthetic_flight.cc
    DEPS retrace::navigator opencv_imgproc opencv_imgcodecs)
  # The header promises C++17 to the ROS adapter: compile it as C++17.
  add_library(navigator_cxx17_check OBJECT navigator_cxx17_check.cc)
  set_target_properties(navigator_cxx17_check PROPERTIES CXX_STANDARD 17)
  target_include_directories(navigator_cxx17_check PRIVATE ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(navigator_cxx17_check PRIVATE opencv_core retrace_build_settings)
  add_dependencies(navigator_test navigator_cxx17_check)
endif()
