retrace_add_module(core
  SOURCES status.cc image.cc
  DEPS opencv_core opencv_imgproc)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(core_test SOURCES status_test.cc image_test.cc DEPS retrace::core)
endif()
