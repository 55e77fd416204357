# Helpers shared by the CLI test scripts (included with -P scripts).

# Runs retrace with ARGN and fails unless it exits non-zero with
# `expected_text` on stderr.
function(expect_failure what expected_text)
  execute_process(COMMAND ${RETRACE} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0)
    message(FATAL_ERROR "${what}: expected a non-zero exit, got 0")
  endif()
  # A signal (an abort, a crash) is reported as text, not an exit code.
  if(NOT rc MATCHES "^[0-9]+$")
    message(FATAL_ERROR "${what}: the process did not exit cleanly (${rc}):\n${err}")
  endif()
  string(FIND "${err}" "${expected_text}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "${what}: stderr lacks '${expected_text}':\n${err}")
  endif()
endfunction()

# Runs retrace with ARGN, fails on a non-zero exit, returns stdout.
function(run_json out_var)
  execute_process(COMMAND ${RETRACE} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "retrace ${ARGN} failed (${rc}): ${err}")
  endif()
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()
