#!/usr/bin/env bash
# `retrace teach` from a video and `retrace fly` of that route, the video as
# the camera (a dry run at its own frame rate), against a scripted PX4 over
# loopback UDP: the flight must complete (reach the route's end), send
# set-points and heartbeats, and write repeat.csv. Also: a bad link URL and
# a missing camera each end with a message.
set -euo pipefail
retrace="$1" autopilot="$2" work="$3"
video=/usr/share/doc/opencv-doc/examples/data/vtest.avi
if [ ! -f "$video" ]; then
  echo "SKIP: opencv-doc's vtest.avi is missing"
  exit 0
fi
rm -rf "$work" && mkdir -p "$work"
{
  echo "image,timestamp,heading_deg,altitude_m"
  for i in $(seq 0 59); do echo "$i,$(awk "BEGIN{print $i / 10}"),57.3,1.5"; done
} > "$work/teach.csv"
"$retrace" teach --video "$video" --telemetry "$work/teach.csv" --every-n 5 --out "$work/route.db" > /dev/null

if "$retrace" fly --route "$work/route.db" --camera "$video" --mavlink udp://:14540 2> "$work/err.txt"; then
  echo "fly with a bad link URL exited 0"; exit 1
fi
grep -q "is not a MAVLink link" "$work/err.txt" || { cat "$work/err.txt"; exit 1; }
if "$retrace" fly --route "$work/route.db" --camera /dev/retrace-no-camera --mavlink udpin://127.0.0.1:0 \
    2> "$work/err.txt"; then
  echo "fly with a missing camera exited 0"; exit 1
fi
grep -q "1 to 65535\|retrace-no-camera" "$work/err.txt" || { cat "$work/err.txt"; exit 1; }

port=$(( 20000 + RANDOM % 20000 ))
"$autopilot" "udpin://127.0.0.1:$port" 25 "$work/autopilot.json" &
autopilot_pid=$!
trap 'kill $autopilot_pid 2>/dev/null || true' EXIT
set +e
"$retrace" fly --route "$work/route.db" --camera "$video" --mavlink "udpout://127.0.0.1:$port" --out "$work/fly" \
  --max-seconds 20 --json > "$work/fly.json" 2> "$work/fly.err"
rc=$?
set -e
kill "$autopilot_pid" 2>/dev/null || true
wait "$autopilot_pid" 2>/dev/null || true
cat "$work/fly.json"
if [ "$rc" -ne 0 ] || ! grep -q '"completed":true' "$work/fly.json"; then
  echo "retrace fly did not complete (exit $rc):"; tail -20 "$work/fly.err"; exit 1
fi
grep -q "fly .* s | PX4 OFFBOARD armed" "$work/fly.err" || { echo "no status line:"; head "$work/fly.err"; exit 1; }
rows=$(( $(wc -l < "$work/fly/repeat.csv") - 1 ))
[ "$rows" -ge 10 ] || { echo "repeat.csv has $rows rows"; exit 1; }
setpoints=$(grep -o '"setpoints":[0-9]*' "$work/fly.json" | cut -d: -f2)
[ "$setpoints" -ge 10 ] || { echo "only $setpoints set-points sent"; exit 1; }
heard=$(grep -o '"setpoints": [0-9]*' "$work/autopilot.json" | cut -d' ' -f2)
heartbeats=$(grep -o '"heartbeats": [0-9]*' "$work/autopilot.json" | cut -d' ' -f2)
[ "$heard" -ge 10 ] && [ "$heartbeats" -ge 1 ] || { echo "the autopilot heard:"; cat "$work/autopilot.json"; exit 1; }
echo "fly: completed, $rows frames, $setpoints set-points sent, $heard heard, $heartbeats heartbeats"
