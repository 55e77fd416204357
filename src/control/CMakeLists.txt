retrace_add_module(control
  SOURCES funnel_lane.cc lateral_offset.cc
  DEPS retrace::localization retrace::features retrace::core
  PRIVATE_DEPS opencv_calib3d)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(control_test
    SOURCES funnel_lane_test.cc lateral_offset_test.cc ../testing/synthetic_route.cc
    DEPS retrace::control)
endif()
