retrace_add_module(heading
  SOURCES heading_registration.cc image_shift.cc orientation_shift.cc grief_training.cc heading_cue.cc
  DEPS retrace::matching retrace::features retrace::core opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_features2d)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(heading_test
    SOURCES heading_registration_test.cc image_shift_test.cc heading_cue_test.cc grief_training_test.cc ../testing/test_data.cc
    DEPS retrace::heading opencv_imgproc opencv_imgcodecs)
endif()
