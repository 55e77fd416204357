# Runs `retrace eval` and `retrace bench localize` on a small slice of the
# real data sets, as a user would, and checks exit codes, JSON keys and the
# report files. Invoked by ctest with -DRETRACE=... -DWORK=... -DDATA=...
file(MAKE_DIRECTORY ${WORK})

include(${CMAKE_CURRENT_LIST_DIR}/cli_test_support.cmake)

# A rate must be a number in [0, 1].
function(expect_rate json)
  string(JSON value ERROR_VARIABLE json_error GET "${json}" ${ARGN})
  if(json_error)
    message(FATAL_ERROR "JSON lacks ${ARGN}: ${json}")
  endif()
  if(value LESS 0 OR value GREATER 1)
    message(FATAL_ERROR "${ARGN} = ${value} is not a fraction in [0, 1]")
  endif()
endfunction()

expect_failure("missing refs" "no such folder" eval localize --refs ${WORK}/nope --queries ${WORK}/nope)
file(WRITE ${WORK}/bad-truth.txt "12 3\nnot numbers\n")
file(MAKE_DIRECTORY ${WORK}/empty)
expect_failure("empty folder" "holds no image files" eval localize --refs ${WORK}/empty --queries ${WORK}/empty)

# eval heading --pairs: what is wrong with the file, named.
file(WRITE ${WORK}/bad-pairs.txt "# REF QUERY dx dy\na.jpg b.jpg 12\n")
expect_failure("short pairs line" "line 2: expected 'REF QUERY dx dy'" eval heading --pairs ${WORK}/bad-pairs.txt)
expect_failure("missing pairs" "cannot open --pairs" eval heading --pairs ${WORK}/none.txt)
expect_failure("pairs and folders" "drop --refs" eval heading --pairs ${WORK}/bad-pairs.txt --refs ${WORK})
expect_failure("no pairs at all" "or --pairs FILE" eval heading --refs ${WORK})
expect_failure("unknown matching" "--matching" eval heading --pairs ${WORK}/bad-pairs.txt --matching best)
expect_failure("negative ratio" "ratio" eval heading --pairs ${WORK}/bad-pairs.txt --ratio -1)
expect_failure("unknown vertical centre" "--vertical-centre" eval heading --pairs ${WORK}/bad-pairs.txt --vertical-centre middle)

set(gardens ${DATA}/gardens-point)
set(stromovka ${DATA}/stromovka-seasons)
if(NOT EXISTS ${gardens}/day_right OR NOT EXISTS ${stromovka}/summer)
  message("SKIP: ${DATA} does not hold gardens-point and stromovka-seasons; only error paths checked")
  return()
endif()

expect_failure("corrupt truth" "expected 'dx dy'"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter --truth ${WORK}/bad-truth.txt)

run_json(localize eval localize --refs ${gardens}/day_right --queries ${gardens}/day_left
  --first 24 --json --report ${WORK}/localize-report)
foreach(method method1 method2 method3 sequential ncc)
  foreach(key success success_pm1)
    expect_rate("${localize}" ${method} ${key})
  endforeach()
  foreach(key entropy ms_per_query)
    string(JSON value ERROR_VARIABLE json_error GET "${localize}" ${method} ${key})
    if(json_error)
      message(FATAL_ERROR "eval localize --json lacks ${method}.${key}: ${localize}")
    endif()
  endforeach()
endforeach()
foreach(file table.md table.csv heatmap_method3.png heatmap_sequential.png segment_curve.png)
  if(NOT EXISTS ${WORK}/localize-report/${file})
    message(FATAL_ERROR "eval localize --report did not write ${file}")
  endif()
endforeach()

# Night frames are 640x360 against 960x540 references: scaled, not refused.
run_json(night eval localize --refs ${gardens}/day_right --queries ${gardens}/night_right --first 8 --json)
string(JSON width GET "${night}" image_width)
if(NOT width EQUAL 960)
  message(FATAL_ERROR "night queries should be scaled to the taught 960 px, got ${width}")
endif()

run_json(place eval localize --refs ${stromovka}/summer --queries ${stromovka}/winter
  --protocol place --first 8 --json)
expect_rate("${place}" sequential success)

run_json(heading eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 6 --json)
expect_rate("${heading}" error_rate)
expect_rate("${heading}" orb error_rate)
expect_rate("${heading}" sift error_rate)
string(JSON pairs GET "${heading}" pairs)
if(NOT pairs EQUAL 6)
  message(FATAL_ERROR "eval heading --first 6 scored ${pairs} pairs")
endif()
# The feature-only default: an 8-pattern ensemble, the vertical limit
# measured from the matches' densest vertical shift.
string(JSON default_patterns GET "${heading}" patterns)
string(JSON default_centre GET "${heading}" vertical_centre)
if(NOT default_patterns EQUAL 8 OR NOT default_centre STREQUAL "densest")
  message(FATAL_ERROR "eval heading defaults: ${default_patterns} patterns, vertical centre ${default_centre}")
endif()

# Random patterns drawn like the committed one, reported as a spread.
run_json(draws eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 4 --no-peers --json --pattern-draws 2 --patterns 1)
foreach(key mean min max)
  expect_rate("${draws}" pattern_draws ${key})
endforeach()
string(JSON draw_count LENGTH "${draws}" pattern_draws error_rates)
if(NOT draw_count EQUAL 2)
  message(FATAL_ERROR "--pattern-draws 2 reported ${draw_count} draws: ${draws}")
endif()

# A pattern ensemble pools the votes of three matchings, the committed
# pattern's among them: more matches than that pattern's alone above.
run_json(ensemble eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 4 --no-peers --json --patterns 3 --pattern-draws 1)
expect_rate("${ensemble}" error_rate)
expect_rate("${ensemble}" pattern_draws mean)
string(JSON ensemble_patterns GET "${ensemble}" patterns)
string(JSON ensemble_matches GET "${ensemble}" mean_matches)
string(JSON single_matches GET "${draws}" mean_matches)
if(NOT ensemble_patterns EQUAL 3 OR ensemble_matches LESS_EQUAL single_matches)
  message(FATAL_ERROR "--patterns 3: ${ensemble_patterns} patterns, ${ensemble_matches} matches per pair "
                      "against ${single_matches} with one pattern")
endif()
expect_failure("no patterns" "patterns"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --patterns 0)

# The STAR (CenSurE) detector in place of Fast-Hessian, BRIEF unchanged.
run_json(star_json eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 4 --no-peers --json --detector star)
expect_rate("${star_json}" error_rate)
string(JSON star_detector GET "${star_json}" detector)
string(JSON star_matches GET "${star_json}" mean_matches)
if(NOT star_detector STREQUAL "star" OR star_matches LESS_EQUAL 0)
  message(FATAL_ERROR "eval heading --detector star: detector ${star_detector}, ${star_matches} matches")
endif()
expect_failure("unknown detector" "detector"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --detector harris)

# A pairs file (planetarium-months lists 330 month pairs): its first 5.
if(EXISTS ${DATA}/planetarium-months/pairs.txt)
  run_json(pairs eval heading --pairs ${DATA}/planetarium-months/pairs.txt --first 5 --no-peers --json)
  expect_rate("${pairs}" error_rate)
  string(JSON pairs_count GET "${pairs}" pairs)
  if(NOT pairs_count EQUAL 5)
    message(FATAL_ERROR "eval heading --pairs --first 5 scored ${pairs_count} pairs")
  endif()
endif()

# Feature votes fused with the whole-image cue, which is also scored alone.
run_json(fused eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 4 --no-peers --json --image-weight 4)
expect_rate("${fused}" error_rate)
expect_rate("${fused}" image error_rate)
expect_rate("${fused}" features_only_error_rate)
expect_rate("${fused}" either_cue_bound)
# The bound counts pairs both cues alone get wrong: never more than either's.
string(JSON fused_bound GET "${fused}" either_cue_bound)
string(JSON fused_features GET "${fused}" features_only_error_rate)
string(JSON fused_image GET "${fused}" image error_rate)
if(fused_bound GREATER fused_features OR fused_bound GREATER fused_image)
  message(FATAL_ERROR "either-cue bound ${fused_bound} above features ${fused_features} or image ${fused_image}")
endif()
string(JSON fused_weight GET "${fused}" image_weight)
if(NOT fused_weight EQUAL 4)
  message(FATAL_ERROR "eval heading --image-weight 4 reported weight ${fused_weight}")
endif()

expect_failure("negative sky weight" "sky-weight"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --sky-weight -1)
expect_failure("negative orientation weight" "orientation-weight"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --orientation-weight -1)
# Every term of the whole-image cue off: refused, not a silent zero cue.
expect_failure("whole-image cue without terms" "not all 0"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --image-weight 4 --orientation-weight 0 --sky-weight 0)
# The intensity template of earlier figures is still one flag away, and
# reported as used.
run_json(intensity eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 4 --no-peers --json --image-weight 3
  --ncc-weight 1 --orientation-weight 0 --sky-weight 0.25)
expect_rate("${intensity}" image error_rate)
string(JSON intensity_ncc GET "${intensity}" ncc_weight)
string(JSON intensity_orientation GET "${intensity}" orientation_weight)
if(NOT intensity_ncc EQUAL 1 OR NOT intensity_orientation EQUAL 0)
  message(FATAL_ERROR "--ncc-weight 1 --orientation-weight 0 reported ${intensity_ncc} / ${intensity_orientation}")
endif()

# The GRIEF-style pattern trained on other images (gardens-point) and
# scored on these: nothing scored was trained on.
run_json(transfer eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --first 4 --no-peers --json --grief-generations 2
  --grief-train-refs ${gardens}/day_right --grief-train-queries ${gardens}/day_left --grief-train-step 50)
expect_rate("${transfer}" grief_transfer error_rate)
expect_rate("${transfer}" grief_transfer error_rate_default_pattern)
string(JSON train_pairs GET "${transfer}" grief_transfer train_pairs)
if(train_pairs LESS 1 OR train_pairs GREATER 4)
  message(FATAL_ERROR "eval heading trained on ${train_pairs} pairs, expected 1-4 (every 50th of 200)")
endif()
expect_failure("train refs without queries" "requires"
  eval heading --refs ${stromovka}/summer --queries ${stromovka}/winter
  --truth ${stromovka}/winter-displacements.txt --grief-generations 1 --grief-train-refs ${gardens}/day_right)

run_json(bench bench localize --keyframes 8 --queries-count 3 --json)
foreach(key window_ms window_step_ms global_ms global_exhaustive_ms index_build_ms)
  string(JSON value ERROR_VARIABLE json_error GET "${bench}" ${key})
  if(json_error OR value LESS_EQUAL 0)
    message(FATAL_ERROR "bench localize --json: bad ${key}: ${bench}")
  endif()
endforeach()
