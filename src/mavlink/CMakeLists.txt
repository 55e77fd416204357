# MAVLink v2 (frame.h, messages.h): an adapter-level module; only the vehicle
# link and the CLI above it include it (docs/modules.md).
retrace_add_module(mavlink
  SOURCES frame.cc messages.cc transport_url.cc udp_transport.cc serial_transport.cc vehicle_telemetry.cc
    control_gate.cc command_protocol.cc vehicle_link.cc
  DEPS retrace::core)

if(RETRACE_BUILD_TESTS)
  find_package(nlohmann_json 3 REQUIRED)
  retrace_add_test(mavlink_test SOURCES mavlink_test.cc transport_test.cc vehicle_link_test.cc command_protocol_test.cc ../testing/scripted_autopilot.cc
    DEPS retrace::mavlink nlohmann_json::nlohmann_json util)
  # The golden frames of an independent implementation (../shared/mavlink).
  target_compile_definitions(mavlink_test PRIVATE
    RETRACE_MAVLINK_REFERENCE_DIR="${RETRACE_SHARED_DATA}/../mavlink")
endif()
