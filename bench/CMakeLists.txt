add_executable(features_bench features_bench.cc)
target_link_libraries(features_bench PRIVATE retrace::features retrace::matching benchmark::benchmark
  opencv_imgcodecs opencv_imgproc opencv_features2d retrace_build_settings)
