# The closed-loop simulator: real OpenGL through EGL (Mesa's llvmpipe on a
# machine without a GPU). It uses only the public API of the modules below.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(nlohmann_json 3 REQUIRED)

retrace_add_module(sim
  SOURCES world.cc world_mesh.cc route_drawing.cc renderer.cc vehicle.cc scenario.cc verdict.cc simulation.cc
  DEPS retrace::navigator retrace::repeat retrace::route retrace::control retrace::core opencv_core
  PRIVATE_DEPS OpenGL::OpenGL OpenGL::EGL nlohmann_json::nlohmann_json opencv_imgproc)

if(RETRACE_BUILD_TESTS)
  # Test suites are named Sim*: the sanitizer run checks them without
  # leak detection (scripts/retrace.sh says why).
  retrace_add_test(sim_test SOURCES sim_test.cc scenario_test.cc verdict_test.cc DEPS retrace::sim opencv_imgproc)
endif()
