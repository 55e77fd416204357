retrace_add_module(repeat
  SOURCES repeat_engine.cc exposure_compensator.cc sensor_targets.cc sensor_bias.cc speed_policy.cc reach_detector.cc climb_on_the_spot.cc route_odometer.cc heading_guide.cc
  DEPS retrace::route retrace::heading retrace::control retrace::localization retrace::features retrace::core)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(repeat_test
    SOURCES repeat_engine_test.cc repeat_parts_test.cc ../testing/test_data.cc ../testing/synthetic_flight.cc
    DEPS retrace::repeat opencv_imgproc opencv_imgcodecs)
endif()
