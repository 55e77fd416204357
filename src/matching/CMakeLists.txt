retrace_add_module(matching
  SOURCES hamming_matcher.cc hamming_kernels.cc
  DEPS retrace::features
  PRIVATE_DEPS hwy::hwy)
target_compile_definitions(retrace_matching PRIVATE HWY_WANT_AVX3_DL HWY_COMPILE_ALL_ATTAINABLE)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(matching_test
    SOURCES hamming_matcher_test.cc ../testing/test_data.cc
    DEPS retrace::matching hwy::hwy opencv_features2d opencv_imgcodecs)
  target_compile_definitions(matching_test PRIVATE HWY_WANT_AVX3_DL HWY_COMPILE_ALL_ATTAINABLE)
endif()
