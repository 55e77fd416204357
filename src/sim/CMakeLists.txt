# The closed-loop simulator: real OpenGL through EGL (Mesa's llvmpipe on a
# machine without a GPU). It uses only the public API of the modules below.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(nlohmann_json 3 REQUIRED)

retrace_add_module(sim
  SOURCES world.cc renderer.cc vehicle.cc simulation.cc
  DEPS retrace::repeat retrace::route retrace::control retrace::core opencv_core
  PRIVATE_DEPS OpenGL::OpenGL OpenGL::EGL nlohmann_json::nlohmann_json opencv_imgproc)

if(RETRACE_BUILD_TESTS)
  # Mesa's llvmpipe driver leaks a few bytes and is unloaded at exit before
  # LeakSanitizer can name it, so no suppression can match it: leak checking
  # is off for this one binary (AddressSanitizer's other checks stay on).
  retrace_add_test(sim_test SOURCES sim_test.cc DEPS retrace::sim opencv_imgproc
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()
