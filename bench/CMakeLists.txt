add_executable(features_bench features_bench.cc)
target_link_libraries(features_bench PRIVATE retrace::features retrace::matching benchmark::benchmark
  opencv_imgcodecs opencv_imgproc opencv_features2d retrace_build_settings)

add_executable(localization_bench localization_bench.cc ../src/testing/synthetic_route.cc)
target_include_directories(localization_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(localization_bench PRIVATE retrace::localization benchmark::benchmark
  retrace_build_settings)

add_executable(heading_bench heading_bench.cc ../src/testing/test_data.cc)
target_include_directories(heading_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(heading_bench PRIVATE retrace::heading benchmark::benchmark opencv_imgproc opencv_imgcodecs
  retrace_build_settings)

add_executable(navigator_bench navigator_bench.cc ../src/testing/test_data.cc ../src/testing/synthetic_flight.cc)
target_include_directories(navigator_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(navigator_bench PRIVATE retrace::navigator benchmark::benchmark opencv_imgproc
  opencv_imgcodecs retrace_build_settings)

add_executable(sim_render_bench sim_render_bench.cc)
target_link_libraries(sim_render_bench PRIVATE retrace::sim benchmark::benchmark retrace_build_settings)

add_executable(lateral_bench lateral_bench.cc)
target_link_libraries(lateral_bench PRIVATE retrace::control benchmark::benchmark retrace_build_settings)
