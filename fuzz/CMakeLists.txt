# libFuzzer targets; configure with CXX=clang++ -DRETRACE_FUZZ=ON.
add_executable(route_reader_fuzz route_reader_fuzz.cc ../apps/retrace/telemetry_csv.cc)
target_include_directories(route_reader_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(route_reader_fuzz PRIVATE retrace::route retrace_build_settings)
target_link_options(route_reader_fuzz PRIVATE -fsanitize=fuzzer)

add_executable(mavlink_parser_fuzz mavlink_parser_fuzz.cc)
target_link_libraries(mavlink_parser_fuzz PRIVATE retrace::mavlink retrace_build_settings)
target_link_options(mavlink_parser_fuzz PRIVATE -fsanitize=fuzzer)
