# Project-wide compile settings live on an interface target, never in the
# global CMAKE_CXX_FLAGS, so that a downstream project embedding retrace does
# not inherit our warning or sanitizer choices.
add_library(retrace_build_settings INTERFACE)
target_compile_options(retrace_build_settings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual
  # Fused multiply-add changes the last bit of float results between SIMD
  # targets (and between SIMD and scalar tails); retrace promises identical
  # keypoints on every target, so contraction stays off.
  -ffp-contract=off)
if(RETRACE_WERROR)
  target_compile_options(retrace_build_settings INTERFACE -Werror)
endif()
if(RETRACE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RETRACE_FUZZ needs clang (libFuzzer); configure with CXX=clang++")
  endif()
  # Coverage instrumentation for libFuzzer in every retrace library.
  target_compile_options(retrace_build_settings INTERFACE -fsanitize=fuzzer-no-link)
  set(RETRACE_SANITIZE ON)
endif()
if(RETRACE_SANITIZE)
  target_compile_options(retrace_build_settings INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(retrace_build_settings INTERFACE -fsanitize=address,undefined)
endif()

# retrace_add_module(NAME SOURCES ... DEPS ... PRIVATE_DEPS ...)
# One static library per module, linked in dependency order (docs/modules.md).
function(retrace_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(retrace_${name} ${ARG_SOURCES})
  add_library(retrace::${name} ALIAS retrace_${name})
  set_target_properties(retrace_${name} PROPERTIES
    EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(retrace_${name}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
    PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(retrace_${name} PUBLIC ${ARG_DEPS}
    PRIVATE ${ARG_PRIVATE_DEPS} $<BUILD_INTERFACE:retrace_build_settings>)
  set_property(GLOBAL APPEND PROPERTY RETRACE_MODULES retrace_${name})
endfunction()

# retrace_add_test(NAME SOURCES ... DEPS ... [PREFIX p]): one gtest binary
# per module; PREFIX goes before every ctest name (e.g. "ros.").
function(retrace_add_test name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main
    retrace_build_settings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_PREFIX}"
    PROPERTIES ENVIRONMENT "RETRACE_SHARED_DATA=${RETRACE_SHARED_DATA}")
endfunction()
