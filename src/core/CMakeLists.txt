retrace_add_module(core
  SOURCES status.cc image.cc image_header.cc jpeg.cc process_memory.cc angles.cc parallel_for.cc
  DEPS opencv_core opencv_imgproc
  PRIVATE_DEPS PkgConfig::TURBOJPEG)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(core_test SOURCES status_test.cc angles_test.cc parallel_for_test.cc image_test.cc jpeg_test.cc process_memory_test.cc image_header_test.cc DEPS retrace::core opencv_imgcodecs)
endif()
