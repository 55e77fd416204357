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
echo "sim batch: 2 seeds in parallel, both completed"
