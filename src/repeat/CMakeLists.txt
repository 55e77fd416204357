retrace_add_module(repeat
  SOURCES repeat_engine.cc
  DEPS retrace::route retrace::control retrace::localization retrace::features retrace::core)
