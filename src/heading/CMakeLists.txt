retrace_add_module(heading
  SOURCES heading_registration.cc image_shift.cc orientation_shift.cc grief_training.cc heading_cue.cc
  DEPS retrace::matching retrace::features retrace::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_features2d)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(heading_test
    SOURCES heading_registration_test.cc image_shift_test.cc heading_cue_test.cc grief_training_test.cc ../testing/test_data.cc
    DEPS retrace::heading opencv_imgproc opencv_imgcodecs)
endif()

# The orientation cells' per-pixel votes (orientation_shift.cc) are a loop
# of float selects. GCC vectorizes such a loop only when it may assume that
# no floating-point operation traps; retrace never enables FP traps, and
# the results are the same bit for bit.
set_source_files_properties(orientation_shift.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
