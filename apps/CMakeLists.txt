find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)

add_executable(retrace_cli
  retrace/main.cc
  retrace/features_command.cc
  retrace/bench_command.cc
  retrace/cli_support.cc
  retrace/cli_validators.cc
  retrace/child_jobs.cc
  retrace/repeat_csv.cc
  retrace/fly_command.cc
  retrace/plots.cc
  retrace/eval_command.cc
  retrace/eval_localize.cc
  retrace/eval_heading.cc
  retrace/eval_heading_grief.cc
  retrace/bench_localize.cc
  retrace/telemetry_csv.cc
  retrace/teach_command.cc
  retrace/repeat_command.cc
  retrace/repeat_flags.cc
  retrace/inspect_command.cc
  retrace/bench_repeat.cc
  retrace/sim_command.cc
  retrace/sim_vehicle_command.cc
  retrace/sim_report.cc)
set_target_properties(retrace_cli PROPERTIES OUTPUT_NAME retrace)
if(TARGET retrace_ros_bag)
  target_link_libraries(retrace_cli PRIVATE retrace_ros_bag)
  target_compile_definitions(retrace_cli PRIVATE RETRACE_HAVE_ROS_BAG)
endif()
target_include_directories(retrace_cli PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(retrace_cli PRIVATE retrace::fly retrace::sim_vehicle retrace::mavlink retrace::sim retrace::navigator retrace::heading retrace::repeat retrace::route retrace::control retrace::localization retrace::features retrace::matching
  CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt
  opencv_imgcodecs opencv_imgproc opencv_features2d opencv_videoio retrace_build_settings)
install(TARGETS retrace_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(RETRACE_BUILD_TESTS)
  # The CLI's contract with users: exit codes, messages and JSON keys.
  add_test(NAME cli_features_json
    COMMAND ${CMAKE_COMMAND} -DRETRACE=$<TARGET_FILE:retrace_cli> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_test
      -P ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_test.cmake)
  # Needs ../shared/data for the real checks; skips (not passes) without it.
  add_test(NAME cli_eval_real_data
    COMMAND ${CMAKE_COMMAND} -DRETRACE=$<TARGET_FILE:retrace_cli> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_eval_test
      -DDATA=${RETRACE_SHARED_DATA} -P ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_eval_test.cmake)
  add_test(NAME cli_teach_repeat_inspect
    COMMAND ${CMAKE_COMMAND} -DRETRACE=$<TARGET_FILE:retrace_cli> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_route_test
      -DDATA=${RETRACE_SHARED_DATA} -P ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_route_test.cmake)
  set_tests_properties(cli_teach_repeat_inspect PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP:")
  retrace_add_test(telemetry_csv_test SOURCES retrace/telemetry_csv_test.cc retrace/telemetry_csv.cc
    DEPS retrace::core)
  # Hostile input (issue 20), crafted at test time.
  add_executable(write_hostile_inputs testing/write_hostile_inputs.cc ../src/testing/test_data.cc)
  target_include_directories(write_hostile_inputs PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(write_hostile_inputs PRIVATE retrace::route retrace::core opencv_imgcodecs opencv_imgproc
    retrace_build_settings)
  add_executable(scripted_autopilot testing/scripted_autopilot_main.cc ../src/testing/scripted_autopilot.cc)
  target_include_directories(scripted_autopilot PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(scripted_autopilot PRIVATE retrace::mavlink retrace_build_settings)
  add_test(NAME cli_fly_dry_run
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_fly_test.sh $<TARGET_FILE:retrace_cli>
      $<TARGET_FILE:scripted_autopilot> ${CMAKE_CURRENT_BINARY_DIR}/cli_fly_test)
  set_tests_properties(cli_fly_dry_run PROPERTIES TIMEOUT 120 SKIP_REGULAR_EXPRESSION "SKIP:")
  # Named Sim*: CI's sanitizer pass runs the simulator's tests apart (llvmpipe).
  # Real time, two processes: run alone in the Release pass (the
  # sanitizers' slowdown is not a vehicle's; scripts/retrace.sh).
  foreach(mode nominal faults ardupilot wind)
    add_test(NAME live.SimVehicle.${mode}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_sim_vehicle_test.sh $<TARGET_FILE:retrace_cli> ${mode}
        ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_vehicle_test_${mode})
    set_tests_properties(live.SimVehicle.${mode} PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "SKIP:")
  endforeach()

  add_test(NAME SimBatch.TwoSeedsInParallelBothComplete
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_sim_batch_test.sh $<TARGET_FILE:retrace_cli>
      ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_batch_test)
  set_tests_properties(SimBatch.TwoSeedsInParallelBothComplete PROPERTIES TIMEOUT 900 SKIP_REGULAR_EXPRESSION "SKIP:")
  add_test(NAME cli_hostile_inputs
    COMMAND ${CMAKE_COMMAND} -DRETRACE=$<TARGET_FILE:retrace_cli> -DWRITER=$<TARGET_FILE:write_hostile_inputs>
      -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_hostile_test -P ${CMAKE_CURRENT_SOURCE_DIR}/retrace/cli_hostile_test.cmake)
  set_tests_properties(cli_hostile_inputs PROPERTIES TIMEOUT 60)
  set_tests_properties(cli_eval_real_data PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP:"
    ENVIRONMENT "RETRACE_SHARED_DATA=${RETRACE_SHARED_DATA}")
endif()

# The library alone repeating a route, for `retrace bench repeat`'s memory
# figure; built beside the CLI, which finds it there.
add_executable(retrace_repeat_memory repeat_memory/main.cc)
set_target_properties(retrace_repeat_memory PROPERTIES OUTPUT_NAME retrace-repeat-memory
  RUNTIME_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:retrace_cli>)
target_link_libraries(retrace_repeat_memory PRIVATE retrace::navigator retrace_build_settings)
install(TARGETS retrace_repeat_memory RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
