# Each launch file parses and resolves its nodes to the executables built
# here (ROS_PACKAGE_PATH points at the build folder, which holds
# package.xml beside retrace_node and retrace_sim_node).
# cmake -DROSLAUNCH=... -DLAUNCH_DIR=... -DBINARY_DIR=... -P launch_files_test.cmake
foreach(pair teach:retrace_node repeat:retrace_node sim_repeat:retrace_node sim_repeat:retrace_sim_node)
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 launch)
  list(GET pair 1 node)
  execute_process(COMMAND ${ROSLAUNCH} --args ${node} ${LAUNCH_DIR}/${launch}.launch route:=/tmp/retrace-none.route
    OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR NOT out MATCHES "${BINARY_DIR}/${node}")
    message(FATAL_ERROR "${launch}.launch does not resolve ${node} to ${BINARY_DIR}/${node}:\n${out}\n${err}")
  endif()
  message(STATUS "${launch}.launch: ${node} -> ${BINARY_DIR}/${node}")
endforeach()
