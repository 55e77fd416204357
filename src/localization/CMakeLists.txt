retrace_add_module(localization
  SOURCES
    match_filter.cc
    keyframe_set.cc
    segment_localizer.cc
    sequential_localizer.cc
    segment_tracker.cc
    difference_rate.cc
    keyframe_index.cc
  DEPS retrace::matching retrace::features retrace::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_calib3d)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(localization_test
    SOURCES
      match_filter_test.cc
      segment_localizer_test.cc
      keyframe_set_test.cc
      sequential_localizer_test.cc
      segment_tracker_test.cc
      difference_rate_test.cc
      ../testing/synthetic_route.cc
      ../testing/test_data.cc
    DEPS retrace::localization opencv_imgproc opencv_imgcodecs)
endif()
