#!/usr/bin/env bash
# `retrace sim batch` in parallel on a short route: two seeds' worlds, one
# process each, a JSON line per flight, the batch report, and issue 18's
# honest assertion: every flight completed (stopped within 1 m of the
# taught end, never 3 m off the path).
set -euo pipefail
retrace="$1" work="$2"
rm -rf "$work" && mkdir -p "$work"
echo '{"route": [[0, -40, 2.0], [3, -28, 2.2], [0, -16, 2.5]]}' > "$work/world.json"
set +e
"$retrace" sim batch --world "$work/world.json" --seeds 1,2 --scenarios nominal --jobs 2 --jsonl --out "$work/out" \
  > "$work/rows.jsonl" 2> "$work/err.txt"
rc=$?
set -e
cat "$work/rows.jsonl"
if grep -q 'simulator: [^"]*EGL' "$work/rows.jsonl" "$work/err.txt"; then
  echo "SKIP: no EGL display here"; exit 0
fi
[ "$(wc -l < "$work/rows.jsonl")" -eq 2 ] || { echo "expected 2 rows"; tail "$work/err.txt"; exit 1; }
for seed in 1 2; do
  grep -q "\"seed\":$seed," "$work/rows.jsonl" || { echo "no row for seed $seed"; exit 1; }
  [ -s "$work/out/seed-$seed/batch.log" ] || { echo "no log for seed $seed"; exit 1; }
done
grep -q "2 of 2 flights completed" "$work/out/index.html" || { echo "report:"; head -c 600 "$work/out/index.html"; exit 1; }
[ "$rc" -eq 0 ] || { echo "sim batch exited $rc"; tail "$work/err.txt"; exit 1; }
if grep -q '"completed":false' "$work/rows.jsonl"; then echo "a flight did not complete"; exit 1; fi
# The default lateral cue is the epipole: its reading is a share of the
# distance to go (lateral_ratio), never metres (lateral_estimate_m); a
# frame without a reading names why (lateral_refusal), one with says none.
steps="$work/out/seed-1/nominal/repeat_steps.csv"
awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
         $col["lateral_estimate_m"] != "" { metres++ } $col["lateral_ratio"] != "" { ratios++ }
         ($col["lateral_ratio"] != "") != ($col["lateral_refusal"] == "none") { unexplained++ }
         $col["lateral_refusal"] == "" { unexplained++ }
         END { print "lateral readings:", ratios + 0, "ratios,", metres + 0, "in metres,", unexplained + 0, "unexplained";
               exit !(col["lateral_ratio"] && col["lateral_refusal"] && ratios > 0 && metres == 0 && !unexplained) }' \
  "$steps" || { echo "$steps: the epipole's readings are not ratios alone, each explained"; exit 1; }

# --reuse-teach: seed 1's folder holds the route this build taught, so it
# is flown again untaught, to the same figures; seed 2's record says it
# was taught otherwise, so it is taught again. The batch runs from a copy
# of the build (the same binary by its contents), and the copy is deleted
# while the batch runs, as a rebuild does: the seeds' processes still fly
# it and still know it taught seed 1 (a path and a file time would not).
sed -i 's/"min_match_fraction":[0-9.e+-]*/"min_match_fraction":0.5/' "$work/out/seed-2/teach.json"
cp "$retrace" "$work/retrace-copy"
"$work/retrace-copy" sim batch --world "$work/world.json" --seeds 1,2 --scenarios nominal --jobs 2 --jsonl \
  --out "$work/out" --reuse-teach > "$work/again.jsonl" 2> "$work/again_err.txt" &
batch=$!
sleep 0.2 && rm "$work/retrace-copy"
wait "$batch" || { echo "the batch from a deleted copy failed"; tail "$work/again_err.txt"; exit 1; }
grep -q "reusing the teach" "$work/out/seed-1/batch.log" || { echo "seed 1 was not reused"; cat "$work/out/seed-1/batch.log"; exit 1; }
grep -q "teaching .* again: taught otherwise" "$work/out/seed-2/batch.log" ||
  { echo "seed 2 was not taught again"; cat "$work/out/seed-2/batch.log"; exit 1; }
grep -q "sim teach" "$work/out/seed-1/batch.log" && { echo "seed 1 was taught again"; exit 1; }
for seed in 1 2; do
  first=$(grep "\"seed\":$seed," "$work/rows.jsonl" | grep -o '"end_error_m":[^,]*')
  again=$(grep "\"seed\":$seed," "$work/again.jsonl" | grep -o '"end_error_m":[^,]*')
  [ -n "$first" ] && [ "$first" = "$again" ] || { echo "seed $seed: $first, then $again"; exit 1; }
done

# A record cut short (a full disk, a hand edit) is named and the seed
# taught again, never taken for a match nor a crash. One seed flies in
# this process, so its log is the batch's own stderr.
head -c 20 "$work/out/seed-1/teach.json" > "$work/cut.json" && mv "$work/cut.json" "$work/out/seed-1/teach.json"
"$retrace" sim batch --world "$work/world.json" --seeds 1 --scenarios nominal --jsonl --out "$work/out" \
  --reuse-teach > "$work/cut.jsonl" 2> "$work/cut_err.txt"
grep -q "teaching .* again: teach.json is not valid JSON" "$work/cut_err.txt" ||
  { echo "seed 1's cut record was not named"; cat "$work/cut_err.txt"; exit 1; }
grep -q '"completed":true' "$work/cut.jsonl" || { echo "seed 1 taught again did not complete"; exit 1; }
echo "sim batch: 2 seeds in parallel, both completed; a reused teach flies as the first, from a deleted copy too; a cut record re-teaches"
