#!/usr/bin/env bash
# Issue 19, part 6: `retrace sim vehicle` (the simulator as a PX4-like
# MAVLink vehicle streaming H.264 over RTP) flown by a separate
# `retrace fly`, over loopback, as two processes.
#   nominal: the flight completes on both sides' terms - fly says it reached
#            the route's end, and the vehicle's ground truth says it stopped
#            within the in-process simulator's 1 m of the taught end, in the
#            3 m corridor; when fly lets go, the vehicle's failsafe holds.
#   faults:  the vehicle starts on the ground, disarmed: fly --takeoff arms
#            it and takes off before asking for OFFBOARD. Then the plug is
#            pulled mid-route - video cut, then the vehicle's MAVLink cut,
#            then the pilot flips to POSCTL: fly hovers (zero set-points,
#            said on stderr) through the first two, and goes silent for
#            good after the third.
#   ardupilot: the vehicle is an ArduCopter on the ground: fly --takeoff
#            asks for GUIDED, arms, takes off with no set-point during the
#            climb (one would end it), then flies the route to its end.
#   wind:    1 m/s of wind from the south-west, across the route; the
#            vehicle's velocity controller holds fly's set-points over the
#            ground, and its LOCAL_POSITION_NED reaches fly's route odometer:
#            the flight completes.
set -euo pipefail
retrace="$1" mode="$2" work="$3"
rm -rf "$work" && mkdir -p "$work"
echo '{"route": [[0, -40, 2.0], [3, -28, 2.2], [0, -16, 2.5]]}' > "$work/world.json"
faults=() fly_extra=()
if [ "$mode" = faults ]; then
  faults=(--on-ground --cut-video 4,1.5 --cut-link 9,2.5 --pilot-switch 15)
  fly_extra=(--takeoff 2)
elif [ "$mode" = ardupilot ]; then
  faults=(--autopilot ardupilot --on-ground)
  fly_extra=(--takeoff 2)
elif [ "$mode" = wind ]; then
  faults=(--wind 0.7,0.7)
fi
port=$(( 20000 + RANDOM % 20000 ))
set +e
timeout 300 "$retrace" sim vehicle --world "$work/world.json" --out "$work/out" --mavlink "udpout://127.0.0.1:$port" \
  --video "127.0.0.1:$(( port + 1 ))" --max-seconds 150 --json "${faults[@]}" > "$work/vehicle.json" 2> "$work/vehicle.err" &
vehicle_pid=$!
set -e
trap 'kill $vehicle_pid 2>/dev/null || true' EXIT
for _ in $(seq 1 240); do [ -f "$work/out/camera.sdp" ] && break; sleep 0.5; done
if [ ! -f "$work/out/camera.sdp" ]; then
  echo "the vehicle wrote no SDP:"; cat "$work/vehicle.err"; exit 1
fi
if grep -q "cannot make an EGL\|no EGL" "$work/vehicle.err"; then echo "SKIP: no EGL"; exit 0; fi
set +e
timeout 200 "$retrace" fly --route "$work/out/route.db" --camera "$work/out/camera.sdp" \
  --mavlink "udpin://127.0.0.1:$port" --set-mode --start-segment 0 --cruise-speed 1 "${fly_extra[@]}" --out "$work/fly" \
  --max-seconds 120 --json > "$work/fly.json" 2> "$work/fly.err"
fly_rc=$?
wait "$vehicle_pid"
vehicle_rc=$?
set -e
echo "fly (exit $fly_rc):"; cat "$work/fly.json"
echo "vehicle (exit $vehicle_rc):"; cat "$work/vehicle.json"
grep -v "^fly .* s |\|h264 @" "$work/fly.err" | grep . || true
grep "sim vehicle .* s:" "$work/vehicle.err" || true

json() {  # json FILE KEY: a top-level number, boolean or string
  grep -o "\"$2\":[^,}]*" "$1" | head -1 | cut -d: -f2- | tr -d '"'
}
fail() { echo "FAIL: $*"; exit 1; }

if [ "$mode" != faults ]; then
  [ "$fly_rc" -eq 0 ] && [ "$(json "$work/fly.json" completed)" = true ] || fail "retrace fly did not reach the end"
  [ "$vehicle_rc" -eq 0 ] && [ "$(json "$work/vehicle.json" completed)" = true ] ||
    fail "the vehicle's ground truth does not agree: $(json "$work/vehicle.json" why)"
  awk -v e="$(json "$work/vehicle.json" end_error_m)" 'BEGIN { exit !(e < 1.0) }' || fail "end error over 1 m"
  rows=$(( $(wc -l < "$work/fly/repeat.csv") - 1 ))
  [ "$rows" -ge 100 ] || fail "repeat.csv has $rows rows"
  # The flight's own columns, found by name: the route odometer ran on the
  # autopilot's ground velocity, and the set-points are logged.
  column_max() {  # column_max NAME: the largest value in repeat.csv's column NAME
    awk -F, -v name="$1" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == name) c = i; next }
      c && ($c + 0 > m) { m = $c + 0 } END { if (!c) exit 1; print m + 0 }' "$work/fly/repeat.csv"
  }
  flown=$(column_max flown_s) || fail "repeat.csv has no flown_s column"
  awk -v f="$flown" 'BEGIN { exit !(f > 1) }' || fail "repeat.csv's route odometer never passed 1 s ($flown)"
  forward=$(column_max command_forward_mps) || fail "repeat.csv has no command_forward_mps column"
  awk -v f="$forward" 'BEGIN { exit !(f > 0.1) }' || fail "repeat.csv logs no forward set-point ($forward)"
  if [ "$mode" != ardupilot ]; then
    grep -q "failsafe: offboard set-points stopped" "$work/vehicle.json" || fail "no failsafe hold after fly let go"
  else
    grep -q '"LOITER -> GUIDED: asked by the companion' "$work/vehicle.json" || fail "fly --takeoff did not ask for GUIDED"
    grep -q '"armed by the companion"' "$work/vehicle.json" || fail "fly --takeoff did not arm the vehicle"
    grep -q '"GUIDED: take-off asked by the companion' "$work/vehicle.json" || fail "fly --takeoff did not take off"
    grep -q '"GUIDED: take-off altitude reached' "$work/vehicle.json" || fail "the take-off did not end at its height"
    [ "$(json "$work/vehicle.json" takeoffs_abandoned)" = 0 ] || fail "a set-point during the climb ended the take-off"
    grep -q "GUIDED: set-points stopped for GUID_TIMEOUT" "$work/vehicle.json" || fail "no GUIDED stop after fly let go"
  fi
  echo "$mode: completed, end error $(json "$work/vehicle.json" end_error_m) m, $rows frames"
  exit 0
fi

# faults
grep -q '"armed by the companion"' "$work/vehicle.json" || fail "fly --takeoff did not arm the vehicle"
grep -q '"POSCTL -> AUTO.TAKEOFF' "$work/vehicle.json" || fail "fly --takeoff did not take off"
grep -q '"AUTO.TAKEOFF -> AUTO.LOITER: take-off altitude reached' "$work/vehicle.json" || fail "the take-off did not end"
grep -q '"AUTO.LOITER -> OFFBOARD' "$work/vehicle.json" || fail "no OFFBOARD after the take-off"
[ "$(json "$work/fly.json" end)" = "pilot took over" ] || fail "fly did not end on the pilot's takeover"
grep -q "fly .* s: no camera frame for .*: hovering" "$work/fly.err" || fail "fly did not say it hovers without video"
grep -q "fly .* s: the autopilot's heartbeat stopped (link lost)" "$work/fly.err" || fail "fly did not say the link is lost"
grep -q "fly .* s: the pilot took over" "$work/fly.err" || fail "fly did not say the pilot took over"
# Per fault, after the grace the link is allowed: the set-points the vehicle
# heard (the "faults" array, in the order video, link, pilot).
faults_json=$(grep -o '"faults":\[[^]]*\]' "$work/vehicle.json")
count() { grep -o "\"$1\":[^,}]*" <<< "$faults_json" | sed -n "$2p" | cut -d: -f2; }
for i in 1 2; do
  [ "$(count setpoints $i)" -ge 1 ] || fail "fault $i: no hover set-points (the link went silent instead)"
  [ "$(count max_setpoint_mps $i)" = 0.0 ] && [ "$(count max_setpoint_dps $i)" = 0.0 ] ||
    fail "fault $i: moving set-points during the fault: $faults_json"
done
[ "$(count setpoints 3)" = 0 ] || fail "set-points after the pilot took over: $faults_json"
echo "faults: hovered through the video and link cuts, silent after the pilot's switch"
