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
expect_failure("a limit that is not a number" "--max-image-megapixels: must be a number" --max-image-megapixels nan
  features ${WORK}/truncated.jpg)
expect_failure("truncated JPEG" "corrupt or truncated" features ${WORK}/truncated.jpg)
expect_failure("a symlink loop as the image" "Too many levels of symbolic links" features ${WORK}/loop/a.jpg)
expect_failure("a symlink loop among the frames" "Too many levels of symbolic links"
  eval localize --refs ${WORK}/loop --queries ${WORK}/loop)
expect_failure("a folder named like a frame" "is not a regular file"
  eval localize --refs ${WORK}/folder-frame --queries ${WORK}/folder-frame)
expect_failure("contact sheet of an empty route" "no keyframes" inspect ${WORK}/empty.route --contact-sheet ${WORK}/s.png)
expect_failure("contact sheet of an unknown format" "no writer for that extension"
  inspect ${WORK}/empty.route --contact-sheet ${WORK}/s.xyz)
# Route integrity: one flipped bit is named, by every command that reads it.
expect_failure("verify a damaged route" "keyframe 1's features: checksum mismatch" inspect ${WORK}/damaged.route --verify)
expect_failure("inspect a damaged route" "keyframe 1's features: checksum mismatch" inspect ${WORK}/damaged.route)
expect_failure("repeat a damaged route" "keyframe 1's features: checksum mismatch" repeat --route ${WORK}/damaged.route
  --images ${WORK}/loop)
expect_failure("a NaN option" "--ratio: must be a number from 0 to 1, not 'nan'" eval heading --refs ${WORK}/loop
  --queries ${WORK}/loop --truth ${WORK}/none.txt --ratio nan)
expect_failure("a negative option" "must be a number above 0, not '-1'" eval heading --refs ${WORK}/loop
  --queries ${WORK}/loop --truth ${WORK}/none.txt --tolerance -1)
expect_failure("a frame rate that is not a number" "--frame-rate: must be a number" repeat --route ${WORK}/empty.route
  --images ${WORK}/loop --frame-rate nan)
expect_failure("a negative start segment" "--start-segment" repeat --route ${WORK}/empty.route --images ${WORK}/loop
  --start-segment -3)
expect_failure("eval heading: a pattern bomb" "--patterns" eval heading --refs ${WORK}/loop --queries ${WORK}/loop
  --truth ${WORK}/none.txt --patterns 100000)

# repeat.csv stays a table when a frame's name holds a comma or a quote.
set(samples /usr/share/doc/opencv-doc/examples/data)
if(NOT EXISTS ${samples}/leuvenA.jpg)
  message(STATUS "SKIP: opencv-doc missing; the repeat.csv check needs its leuven images")
  return()
endif()
file(MAKE_DIRECTORY ${WORK}/taught ${WORK}/flown)
file(COPY ${samples}/leuvenA.jpg ${samples}/leuvenB.jpg DESTINATION ${WORK}/taught)
file(COPY_FILE ${samples}/leuvenA.jpg "${WORK}/flown/a,first.jpg")
file(COPY_FILE ${samples}/leuvenB.jpg "${WORK}/flown/b\"second.jpg")
file(WRITE ${WORK}/taught.csv "image,timestamp,heading_deg,altitude_m\nleuvenA.jpg,0,90,1.5\nleuvenB.jpg,1,91,1.6\n")
# An empty argument does not survive expect_failure's ARGN, so directly.
execute_process(COMMAND ${RETRACE} teach --images ${WORK}/taught --telemetry ${WORK}/taught.csv --out ""
  RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "no route file given")
  message(FATAL_ERROR "teach --out '': expected exit 1 and 'no route file given', got ${rc}: ${err}")
endif()
run_json(teach teach --images ${WORK}/taught --telemetry ${WORK}/taught.csv --out ${WORK}/leuven.route --every-n 1
  --overwrite --json)
run_json(verify inspect ${WORK}/leuven.route --verify --json)
if(NOT verify MATCHES "\"whole\":true" OR NOT verify MATCHES "\"checksummed\":true")
  message(FATAL_ERROR "inspect --verify of a fresh route: ${verify}")
endif()
run_json(repeat repeat --route ${WORK}/leuven.route --images ${WORK}/flown --out ${WORK}/repeat --start-segment 0 --json)
file(STRINGS ${WORK}/repeat/repeat.csv lines)
list(GET lines 0 header)
list(GET lines 1 first)
list(GET lines 2 second)
if(NOT first MATCHES "^0,\"a,first.jpg\"," OR NOT second MATCHES "^1,\"b\"\"second.jpg\",")
  message(FATAL_ERROR "repeat.csv does not quote the frame names:\n${first}\n${second}")
endif()

# Many bad frames: a few lines and a count, and a teach that recorded
# nothing says no route was written (and leaves no file).
set(missing "image,timestamp,heading_deg,altitude_m\n")
foreach(i RANGE 1 30)
  string(APPEND missing "missing${i}.jpg,${i},90,1.5\n")
endforeach()
file(WRITE ${WORK}/missing.csv "${missing}")
execute_process(COMMAND ${RETRACE} teach --images ${WORK}/taught --telemetry ${WORK}/missing.csv
  --out ${WORK}/nothing.route RESULT_VARIABLE rc ERROR_VARIABLE err)
string(REGEX MATCHALL "no such file" shown "${err}")
list(LENGTH shown shown_count)
if(NOT rc EQUAL 1 OR NOT err MATCHES "25 more frame problem" OR NOT err MATCHES "no route was written"
   OR shown_count GREATER 6 OR EXISTS ${WORK}/nothing.route)
  message(FATAL_ERROR "teach of 30 missing frames: rc ${rc}, ${shown_count} lines shown:\n${err}")
endif()

# A repeat whose every frame fails says so first.
file(MAKE_DIRECTORY ${WORK}/unusable)
file(COPY ${WORK}/truncated.jpg DESTINATION ${WORK}/unusable)
expect_failure("a repeat with no usable frame" "none of the 1 frames could be used"
  repeat --route ${WORK}/leuven.route --images ${WORK}/unusable --out ${WORK}/repeat-unusable)
file(WRITE ${WORK}/zero.route "")
expect_failure("an empty route file" "is empty: not a route" inspect ${WORK}/zero.route)

# A disk that fills mid-teach, on a real small file system where the test
# may mount one (root, in a container that allows it); route_test covers
# the same with a file-size limit everywhere. The mount goes before any
# Simulator world files and scenario names (issue 18): refused before any
# rendering, naming the key.
file(WRITE ${WORK}/desert.json "{\"landscape\": \"desert\"}")
expect_failure("an unknown landscape" "landscape must be mixed, forest, open-field or snow"
  sim teach --world ${WORK}/desert.json --out ${WORK}/sim)
file(WRITE ${WORK}/both.json "{\"route_from_seed\": true, \"route\": [[0, 0, 2], [0, 10, 2]]}")
expect_failure("a route given and drawn" "give waypoints or it, not both" sim teach --world ${WORK}/both.json
  --out ${WORK}/sim)
file(WRITE ${WORK}/forest.json "{\"trees\": 100000000}")
expect_failure("a forest too large to draw" "rocks and trees must be in" sim teach --world ${WORK}/forest.json
  --out ${WORK}/sim)
expect_failure("an unknown scenario" "unknown scenario 'fog' (nominal," sim batch --seeds 1 --scenarios dusk,fog
  --out ${WORK}/sim)
# check can fail, so a failed run leaves no mount behind.
file(MAKE_DIRECTORY ${WORK}/full)
execute_process(COMMAND mount -t tmpfs -o size=200k retrace-full ${WORK}/full RESULT_VARIABLE mounted
  OUTPUT_QUIET ERROR_QUIET)
if(NOT mounted EQUAL 0)
  message(STATUS "SKIP (full disk only): cannot mount a 200 KB tmpfs here (needs root)")
  return()
endif()
execute_process(COMMAND ${RETRACE} teach --images ${WORK}/taught --telemetry ${WORK}/taught.csv
  --out ${WORK}/full/r.route --every-n 1 RESULT_VARIABLE full_rc ERROR_VARIABLE full_err)
execute_process(COMMAND ${RETRACE} inspect ${WORK}/full/r.route --verify --json RESULT_VARIABLE kept_rc
  OUTPUT_VARIABLE kept ERROR_VARIABLE kept_err)
execute_process(COMMAND umount ${WORK}/full)
if(NOT full_rc EQUAL 1 OR NOT full_err MATCHES "the disk is full" OR NOT full_err MATCHES "1 keyframe kept"
   OR NOT full_err MATCHES "too few to repeat")
  message(FATAL_ERROR "teach onto a full disk: rc ${full_rc}:\n${full_err}")
endif()
if(NOT kept_rc EQUAL 0 OR NOT kept MATCHES "\"whole\":true" OR NOT kept MATCHES "\"keyframes\":1")
  message(FATAL_ERROR "the keyframe a full disk let through is not whole (${kept_rc}): ${kept}${kept_err}")
endif()
