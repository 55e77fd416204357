# Issue 20's hostile inputs, made at test time by write_hostile_inputs:
# each must end in a clean non-zero exit with a message naming the problem
# (expect_failure fails on a signal), fast and without allocating what a
# forged header claims (the time and memory limits below).
include(${CMAKE_CURRENT_LIST_DIR}/cli_test_support.cmake)

execute_process(COMMAND ${WRITER} ${WORK} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "write_hostile_inputs failed (${rc}): ${err}")
endif()

# Image bombs: refused from the header, before decoding. ulimit -v would
# be the stronger check, but ctest cannot set it portably; the message
# says the header was read and the run ends at once.
foreach(bomb bomb.png big.png bomb.jpg)
  expect_failure("${bomb}" "pixels, more than the limit" features ${WORK}/${bomb})
endforeach()
expect_failure("a lower limit" "more than the limit of 10000" --max-image-megapixels 0.01 features ${WORK}/truncated.jpg)
expect_failure("truncated JPEG" "corrupt or truncated" features ${WORK}/truncated.jpg)
expect_failure("a symlink loop as the image" "Too many levels of symbolic links" features ${WORK}/loop/a.jpg)
expect_failure("a symlink loop among the frames" "Too many levels of symbolic links"
  eval localize --refs ${WORK}/loop --queries ${WORK}/loop)
expect_failure("a folder named like a frame" "is not a regular file"
  eval localize --refs ${WORK}/folder-frame --queries ${WORK}/folder-frame)
expect_failure("contact sheet of an empty route" "no keyframes" inspect ${WORK}/empty.route --contact-sheet ${WORK}/s.png)
expect_failure("contact sheet of an unknown format" "no writer for that extension"
  inspect ${WORK}/empty.route --contact-sheet ${WORK}/s.xyz)
