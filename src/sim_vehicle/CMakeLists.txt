# The simulator as a MAVLink vehicle: a simulated PX4 (pure), the H.264/RTP
# video downlink, and the real-time loop joining them to the simulator.
# Above both sim and mavlink (docs/modules.md); nothing below includes it.
retrace_add_module(sim_vehicle
  SOURCES autopilot_model.cc rtp_video.cc live_vehicle.cc
  DEPS retrace::sim retrace::mavlink retrace::navigator
  PRIVATE_DEPS PkgConfig::LIBAV)

if(RETRACE_BUILD_TESTS)
  # Suites named Sim*: they render (scripts/retrace.sh's sanitizer pass).
  retrace_add_test(sim_vehicle_test SOURCES autopilot_model_test.cc rtp_video_test.cc ../testing/scripted_autopilot.cc
    DEPS retrace::sim_vehicle retrace::fly)
endif()
