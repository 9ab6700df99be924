#!/bin/sh
# Runs inside the booted guest (vm_boot.sh), as root, once multi-user is reached: checks the
# packaged forkliftd as systemd runs it and prints one "VMCHECK ok|FAIL NAME: detail" line per
# check and a summary line to the serial console, then powers the guest off.
# Users: `op` is in group forkliftd (an operator), `other` is not.
passed=0
failed=0
ok() { echo "VMCHECK ok $1: $2"; passed=$((passed + 1)); }
bad() { echo "VMCHECK FAIL $1: $2"; failed=$((failed + 1)); }
check() { if [ "$2" = 0 ]; then ok "$1" "$3"; else bad "$1" "$3"; fi; }
prop() { systemctl show forkliftd -p "$1" --value; }
status_json() { runuser -u op -- forkliftctl status --json 2> /tmp/status.err; }
wait_active() {
  i=0
  while [ "$(prop ActiveState)" != active ] && [ $i -lt "$1" ]; do sleep 0.2; i=$((i + 1)); done
  [ "$(prop ActiveState)" = active ]
}

echo "VMCHECK begin: $(uname -srm), $(systemctl --version | head -1)"

# The package enabled the unit for the next boot (and never started it at install).
wait_active 300
check enabled-at-boot $? "$(systemctl is-enabled forkliftd), $(prop ActiveState) after boot"

# Type=notify: "active" only once the loop has run (the daemon sends READY=1 after ten cycles).
# Restart without waiting, watch the state, and ask the loop's cycle count the moment it is
# active.
systemctl restart --no-block forkliftd
seen_activating=no
i=0
while [ $i -lt 600 ]; do
  state=$(prop ActiveState)
  [ "$state" = activating ] && seen_activating=yes
  [ "$state" = active ] && break
  sleep 0.05
  i=$((i + 1))
done
cycles=$(status_json | jq -r .loop.cycles)
start_us=$(prop ExecMainStartTimestampMonotonic)
active_us=$(prop ActiveEnterTimestampMonotonic)
gap_ms=$(((active_us - start_us) / 1000))
[ "$state" = active ] && [ "$seen_activating" = yes ] && [ "${cycles:-0}" -ge 10 ] &&
  [ "$gap_ms" -ge 100 ]
check notify-after-loop $? "activating seen: $seen_activating, active ${gap_ms} ms after exec, loop cycles at active: $cycles"

# The operator's group may ask; anyone else is refused, and told why.
json=$(status_json)
# The safety state is reported, not asserted: under emulation (no KVM) a starved cycle may
# latch the supervisor, which is what it is for.
printf '%s' "$json" | jq -e '.loop.rate_hz == 100 and .loop.loop_heap_allocations == 0' \
  > /dev/null
check operator-status $? "$(printf '%s' "$json" | jq -c '{rate_hz: .loop.rate_hz,
  overruns: .loop.overruns, loop_heap_allocations: .loop.loop_heap_allocations,
  safety: .safety.state, reason: .safety.reason}')"
out=$(runuser -u other -- forkliftctl status 2>&1)
rc=$?
expected="cannot reach forkliftd at /run/forkliftd/forkliftd.sock: Permission denied"
[ $rc -ne 0 ] && printf '%s' "$out" | grep -qF "$expected"
check other-user-refused $? "exit $rc: $out"

# A stuck loop (the whole process stopped): the watchdog kills it and systemd restarts it, and
# the new daemon starts with the truck stopped and no mission.
pid=$(prop MainPID)
restarts=$(prop NRestarts)
kill -STOP "$pid"
i=0
while [ "$(prop MainPID)" = "$pid" ] || [ "$(prop ActiveState)" != active ]; do
  [ $i -ge 300 ] && break
  sleep 0.1
  i=$((i + 1))
done
json=$(status_json)
result=$(journalctl -b -u forkliftd -o cat | grep -c "Watchdog timeout")
[ "$(prop MainPID)" != "$pid" ] && [ "$(prop NRestarts)" -gt "$restarts" ] &&
  [ "$result" -ge 1 ] &&
  printf '%s' "$json" | jq -e '.vehicle.speed_mps == 0 and .mission.state == "idle"' > /dev/null
check watchdog-restart $? "pid $pid -> $(prop MainPID), restarts $restarts -> $(prop NRestarts), watchdog lines $result, $(printf '%s' "$json" | jq -c '{speed_mps: .vehicle.speed_mps, mission: .mission.state}')"

# systemctl stop: the daemon's own controlled stop (SIGTERM), a clean exit.
pid=$(prop MainPID)
systemctl stop forkliftd
rc=$?
lines=$(journalctl -b _PID="$pid" -o cat)
printf '%s' "$lines" | grep -q "stopping the truck" &&
  printf '%s' "$lines" | grep -q "forkliftd stopped cleanly"
stopped=$?
[ $rc = 0 ] && [ $stopped = 0 ] && [ "$(prop Result)" = success ] &&
  [ "$(prop ExecMainStatus)" = 0 ]
check controlled-stop $? "systemctl stop exit $rc, result $(prop Result), exit status $(prop ExecMainStatus), stop lines found: $([ $stopped = 0 ] && echo yes || echo no)"

# The daemon's own lines (not systemd's about the unit) at their priorities.
warn=$(journalctl -b _SYSTEMD_UNIT=forkliftd.service _PID="$pid" -p warning..warning -o cat)
info=$(journalctl -b _SYSTEMD_UNIT=forkliftd.service _PID="$pid" -p info..info -o cat)
printf '%s' "$warn" | grep -q "safety: stopped and latched: shutdown" &&
  printf '%s' "$info" | grep -q "serving on /run/forkliftd/forkliftd.sock" &&
  ! printf '%s' "$info" | grep -q "stopped and latched" &&
  ! printf '%s\n%s' "$warn" "$info" | grep -q "^<[0-9]>"
check journal-priorities $? "$(printf '%s\n' "$warn" | grep -c .) warning and $(printf '%s\n' "$info" | grep -c .) info lines from the last daemon"

# The recording the service wrote into its state directory (the only place the sandbox lets it
# write): the newest run, stopped cleanly above, replays with no difference.
replay=$(forkliftctl replay --json /var/lib/forkliftd/rec)
rc=$?
[ $rc = 0 ] && [ "$(printf '%s' "$replay" | jq -r '.identical and .decisions_compared')" = true ] &&
  [ "$(printf '%s' "$replay" | jq -r '.cycles > 100')" = true ] &&
  [ "$(stat -c %U /var/lib/forkliftd/rec)" = forkliftd ]
check recording-replays $? "exit $rc: $(printf '%s' "$replay" | jq -c '{identical, cycles, scans, missing_scans, detection_differences, decision_differences, notes, first: (.first_differences // [])[:3]}'), $(ls /var/lib/forkliftd/rec | tr '\n' ' ')"

echo "VMCHECK summary: $passed passed, $failed failed"
sync
systemctl poweroff
