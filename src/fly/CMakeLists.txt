# The on-board flight: live cameras and the Flight loop (navigator + MAVLink
# vehicle link). Adapter level: videoio stays out of the navigator's
# libraries, whose memory the on-board process counts (docs/teach_repeat.md).
retrace_add_module(fly
  SOURCES camera_source.cc flight.cc
  DEPS retrace::navigator retrace::mavlink opencv_videoio)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(fly_test SOURCES fly_test.cc ../testing/test_data.cc ../testing/scripted_autopilot.cc
    DEPS retrace::fly retrace::sim_vehicle opencv_imgcodecs)
endif()
