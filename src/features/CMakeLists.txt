retrace_add_module(features
  SOURCES
    integral_image.cc
    hessian_kernels.cc
    fast_hessian.cc
    surf_orientation.cc
    brief.cc
    brief_pattern.cc
    diamond_integral.cc
    star_detector.cc
    feature_extractor.cc
    opencv_interop.cc
  DEPS retrace::core opencv_core
  PRIVATE_DEPS hwy::hwy opencv_imgproc)
# Compile every x86 target Highway has, AVX-512 with VPOPCNTDQ/VBMI2
# (AVX3_DL) included, plus the portable fallback, so tests can check each.
target_compile_definitions(retrace_features PRIVATE HWY_WANT_AVX3_DL HWY_COMPILE_ALL_ATTAINABLE)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(features_test
    SOURCES
      fast_hessian_test.cc
      hessian_kernels_test.cc
      brief_test.cc
      feature_extractor_test.cc
      star_detector_test.cc
      ../testing/test_data.cc
      ../testing/allocation_counter.cc
    DEPS retrace::features hwy::hwy opencv_features2d opencv_imgcodecs opencv_calib3d)
endif()
if(RETRACE_BUILD_TESTS)
  # The test enumerates targets with the same list the kernels were built for.
  target_compile_definitions(features_test PRIVATE HWY_WANT_AVX3_DL HWY_COMPILE_ALL_ATTAINABLE)
endif()
