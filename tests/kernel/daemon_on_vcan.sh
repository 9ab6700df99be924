#!/usr/bin/env bash
# Runs inside User-Mode Linux (run_in_uml.sh --sh), with vcan0 up. The bench set-up on a real bus:
# the simulated truck as its own process on vcan0 (`forkliftctl sim truck`), forkliftd on vcan0,
# candump recording. Checks that
#  - forkliftd engages the truck and `forkliftctl jog` moves it over real SocketCAN;
#  - `forkliftctl can monitor` decodes the frames with the DBC;
#  - every frame candump saw has a correct CRC and rolling counter (`forkliftctl can check`);
#  - killing forkliftd makes the truck time out, brake and stand still.
# Usage: daemon_on_vcan.sh BUILD_DIR
set -euo pipefail
build=$1
src=$(cd "$(dirname "$0")/../.." && pwd)
forkliftd=$build/src/forkliftd
ctl=$build/tools/forkliftctl
work=$(mktemp -d /run/forklift-vcan.XXXXXX)   # /run is the guest's tmpfs: unix sockets work there
sock=$work/ctl.sock
# UML's timers are coarse and CI runs it beside other work: a feedback gap of 100 ms is common
# there, so the daemon's feedback timeout is relaxed to 0.5 s for this test (the truck keeps its
# own 100 ms command timeout, which is what the test checks).
sed -e 's|^can = .*|can = "socketcan:vcan0"|' -e "s|^socket = .*|socket = \"$sock\"|" \
    -e 's|^feedback_timeout_s = .*|feedback_timeout_s = 0.5|' \
    -e 's|^state_timeout_s = .*|state_timeout_s = 0.5|' \
    -e 's|^realtime_priority = .*|realtime_priority = 20|' \
    "$src/config/bench.toml" > "$work/vcan.toml"

# Whatever happens, leave no truck, daemon or candump behind (a second run may follow).
trap 'kill -9 $(jobs -p) 2>/dev/null || true' EXIT
fail() { echo "daemon_on_vcan: FAIL: $*"; echo "--- truck"; cat "$work/truck.out" || true;
         echo "--- daemon"; tail -20 "$work/daemon.log" || true; exit 1; }

# The guest has one CPU, shared by the truck, the daemon, candump and this script's forkliftctl
# calls (each a fork and exec, slow under UML). The two halves of the control loop run
# SCHED_FIFO in the guest, as they would on the vehicle, so the polling cannot starve them;
# candump keeps a 4 MiB socket buffer, so a late candump loses no frame for `can check`.
candump -L -r 4194304 vcan0 > "$work/candump.log" &
candump_pid=$!
chrt -f 20 "$ctl" sim truck --can socketcan:vcan0 --seconds 120 > "$work/truck.out" 2>&1 &
truck_pid=$!
"$forkliftd" --config "$work/vcan.toml" > "$work/daemon.log" 2>&1 &
daemon_pid=$!

# "SPEED DISTANCE": the wheel speed the truck reports and the distance the daemon's odometry has
# counted, both from the "vehicle" object of the status ("command" has a speed_mps too, the
# commanded one, and comes first in the sorted JSON).
truck_motion() {
  "$ctl" --socket "$sock" status --json |
    awk '/^  "vehicle": \{/ { v = 1 }
         v && /"distance_m":/ { d = $2; gsub(/[^-0-9.e]/, "", d) }
         v && /"speed_mps":/ { s = $2; gsub(/[^-0-9.e]/, "", s); print s, d; exit }'
}

ready=""
for _ in $(seq 1 200); do
  if "$ctl" --socket "$sock" status --json 2>/dev/null | grep -q -e '"mode": "ACTIVE"' -e '"mode": "READY"'; then
    ready=yes; break
  fi
  sleep 0.05
done
[[ -n $ready ]] || fail "no feedback from the truck"
# If a scheduling gap under UML latched the supervisor (a late feedback report, or the truck's own
# 100 ms timeout), the operator's reset clears it (a no-op otherwise); then the jog. Three tries:
# UML beside other work can stall the guest for longer than any of those timeouts.
# Moving: the truck reported 0.45 m/s, or the odometry counted 1 m since the jog began (a poll
# in a starved guest can miss the seconds at speed, not the distance).
moving=""
speed=""
distance=""
for attempt in 1 2 3; do
  "$ctl" --socket "$sock" reset || fail "reset refused"
  sleep 0.5
  # (No process substitution: the guest has no /dev/fd.)
  motion=$(truck_motion)
  start=${motion#* }
  "$ctl" --socket "$sock" jog --speed 0.5 --steer 0 --for 5 || { echo "attempt $attempt: jog refused"; continue; }
  for _ in $(seq 1 200); do
    motion=$(truck_motion)
    speed=${motion% *}
    distance=${motion#* }
    if awk -v v="$speed" -v d="$distance" -v s="$start" 'BEGIN { exit !(v > 0.45 || d - s >= 1.0) }'; then
      moving=yes
      break
    fi
    sleep 0.05
  done
  [[ -n $moving ]] && break
  echo "attempt $attempt: the truck neither reached 0.45 m/s nor went 1 m (last $speed m/s, $distance m from $start m)"
done
[[ -n $moving ]] || fail "the truck did not move under the jog (last $speed m/s, $distance m)"
echo "moving: $speed m/s, odometry $distance m (from $start m)"
"$ctl" --socket "$sock" status
"$ctl" can monitor --iface vcan0 --count 200 --seconds 5 > "$work/monitor.out" || fail "can monitor failed"
grep -q "SteeringCmd" "$work/monitor.out" && grep -q "WheelReport" "$work/monitor.out" \
  || fail "can monitor did not decode the frames: $(head -3 "$work/monitor.out")"
! grep -q "crc=BAD" "$work/monitor.out" || fail "can monitor saw a bad CRC"
head -9 "$work/monitor.out"
# Stop the commands only after the jog has carried the truck 1 m (about 2 s of the 5 s jog):
# the truck's own odometer is checked against that below, and "moving" above can be seen after
# 0.3 m, which left the distance to how long status and can monitor happened to take.
far=""
for _ in $(seq 1 100); do
  motion=$(truck_motion)
  distance=${motion#* }
  if awk -v d="$distance" -v s="$start" 'BEGIN { exit !(d - s >= 1.0) }'; then
    far=yes
    break
  fi
  sleep 0.05
done
[[ -n $far ]] || fail "the jog did not carry the truck 1 m (odometry $distance m from $start m)"

kill -9 "$daemon_pid"            # the command stream stops dead
sleep 1.5                        # the truck times out (100 ms) and brakes to a stop
kill -TERM "$truck_pid"
wait "$truck_pid" || fail "sim truck exited with an error"
kill "$candump_pid"; wait "$candump_pid" 2>/dev/null || true

cat "$work/truck.out"
grep -q "reason COMMAND_TIMEOUT" "$work/truck.out" || fail "truck did not report COMMAND_TIMEOUT"
grep -qE "timeouts [1-9][0-9]*;" "$work/truck.out" || fail "truck did not time out"
grep -q "speed 0.000 m/s" "$work/truck.out" || fail "truck is not standing still"
# The truck's own odometer, independent of the daemon's status: the jog moved it.
travelled=$(sed -n 's/.*travelled \([0-9.]*\) m.*/\1/p' "$work/truck.out" | tail -1)
awk -v d="$travelled" 'BEGIN { exit !(d >= 1.0) }' || fail "the truck travelled ${travelled:-?} m, not >= 1 m"
"$ctl" can check --log "$work/candump.log" || fail "candump saw bad frames"
echo "daemon_on_vcan: OK ($(wc -l < "$work/candump.log") frames checked)"
rm -rf "$work"
