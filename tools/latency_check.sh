#!/usr/bin/env bash
# Wake-up lateness of forkliftd's loop thread next to cyclictest's, in the same run, on the same
# machine: forkliftd --config CONFIG --run-for D --stats-json, and cyclictest (one thread, the
# loop's interval, same scheduling class, on the loop's phase) started the moment forkliftd's loop
# starts and running as long. Prints one table and, with --out, writes every figure and the
# machine as JSON. Timing figures are for docs/latency.md; never assert them in CI.
#
#   tools/latency_check.sh [--config FILE] [--duration D] [--fifo PRIO] [--out FILE]
#                          [--forkliftd PATH] [--loop KEY=VALUE]... [--label TEXT]
#                          [--ct-offset US|none] [--mission 'ARGS'] [--trace DIR]
#
#   --config FILE     forkliftd configuration (default config/sim.toml)
#   --duration D      seconds, or 30s / 2m (default 30s)
#   --fifo PRIO       SCHED_FIFO at PRIO for both: cyclictest --policy=fifo -p PRIO, forkliftd
#                     through a temporary copy of the configuration with [loop] realtime_priority
#                     (needs root or CAP_SYS_NICE / an RLIMIT_RTPRIO that allows PRIO)
#   --out FILE        JSON with all figures and the machine (nproc, kernel, load average)
#   --forkliftd PATH  the binary (default build/release/src/forkliftd; or $FORKLIFTD)
#   --loop KEY=VALUE  override a [loop] key in the temporary copy, e.g. --loop lock_memory=true
#                     --loop 'cpu_affinity=[1]' (repeatable; realtime_priority is --fifo's)
#   --label TEXT      a name for this run in the table and the JSON
#   --ct-offset US    cyclictest's deadlines US microseconds after the loop's (default 200):
#                     forkliftd's loop deadlines are whole multiples of its period of
#                     CLOCK_MONOTONIC, and cyclictest --secaligned US puts its own on the same grid
#                     plus US. "none": cyclictest at whatever phase it starts on (as before; then
#                     the two maxima differ by up to a period by the phase alone, docs/latency.md)
#   --mission 'ARGS'  1 s after the loop starts, forkliftctl ARGS on forkliftd's socket, e.g.
#                     'pickup --from ground --voi 6,0.4,1' (config/scenarios/ground_epal.toml's
#                     pallet); forkliftctl next to forkliftd (BUILD/tools/) or $FORKLIFTCTL
#   --trace DIR       (root) record scheduler and hrtimer events with ftrace during the run, keep
#                     them in DIR/trace.txt, and split every wake-up of the loop thread (fl-loop)
#                     and of cyclictest into timer expiry, queueing and running, with what held
#                     the CPU meanwhile and whether the CPU was dark (not running at all)
#
# cyclictest runs with --default-system (it does not set /dev/cpu_dma_latency, which would tune
# the whole machine for forkliftd too), -q, and a 1 us histogram to 200 ms (--histfile), from which
# its p50/p99 are computed; min/avg/max are its own summary lines. $CYCLICTEST overrides the
# binary. Exit: 0 measured, 1 a run failed, 2 bad arguments, 3 a tool is missing.
set -euo pipefail

die() {
  echo "latency_check: $2" >&2
  exit "$1"
}

repo_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
config="$repo_root/config/sim.toml"
duration="30s"
fifo=0
out=""
label=""
ct_offset=200
trace_dir=""
mission=""
forkliftd="${FORKLIFTD:-$repo_root/build/release/src/forkliftd}"
cyclictest="${CYCLICTEST:-cyclictest}"
loop_overrides=()

while [[ $# -gt 0 ]]; do
  case "$1" in
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --duration) duration="${2:?--duration needs a value}"; shift 2 ;;
    --fifo) fifo="${2:?--fifo needs a priority}"; shift 2 ;;
    --out) out="${2:?--out needs a file}"; shift 2 ;;
    --forkliftd) forkliftd="${2:?--forkliftd needs a path}"; shift 2 ;;
    --loop) loop_overrides+=("${2:?--loop needs KEY=VALUE}"); shift 2 ;;
    --label) label="${2:?--label needs a text}"; shift 2 ;;
    --ct-offset) ct_offset="${2:?--ct-offset needs microseconds or none}"; shift 2 ;;
    --trace) trace_dir="${2:?--trace needs a directory}"; shift 2 ;;
    --mission) mission="${2:?--mission needs forkliftctl arguments}"; shift 2 ;;
    -h | --help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) die 2 "unknown argument '$1' (see --help)" ;;
  esac
done

case "$duration" in
  *m) seconds=$(( ${duration%m} * 60 )) ;;
  *s) seconds="${duration%s}" ;;
  *) seconds="$duration" ;;
esac
[[ "$seconds" =~ ^[0-9]+$ && "$seconds" -ge 1 ]] || die 2 "--duration must be whole seconds >= 1 (30, 30s, 2m)"
[[ "$fifo" =~ ^[0-9]+$ && "$fifo" -le 99 ]] || die 2 "--fifo must be a priority 1..99"
[[ "$ct_offset" == none || "$ct_offset" =~ ^[0-9]+$ ]] || die 2 "--ct-offset must be microseconds or none"
[[ -f "$config" ]] || die 2 "no configuration file '$config'"
for o in "${loop_overrides[@]+"${loop_overrides[@]}"}"; do
  [[ "$o" =~ ^(rate_hz|cpu_affinity|lock_memory)=.+$ ]] ||
    die 2 "--loop '$o': KEY=VALUE with KEY rate_hz, cpu_affinity or lock_memory"
done

command -v "$cyclictest" > /dev/null 2>&1 ||
  die 3 "cyclictest not found ('$cyclictest'); install rt-tests (apt-get install rt-tests) or set \$CYCLICTEST"
command -v python3 > /dev/null 2>&1 || die 3 "python3 not found (it parses the figures)"
command -v setsid > /dev/null 2>&1 || die 3 "setsid not found (util-linux)"
[[ -x "$forkliftd" ]] ||
  die 3 "forkliftd not found at '$forkliftd' (build the release preset, or --forkliftd PATH)"
forkliftctl="${FORKLIFTCTL:-$(dirname "$(dirname "$forkliftd")")/tools/forkliftctl}"
if [[ -n "$mission" ]]; then
  [[ -x "$forkliftctl" ]] || die 3 "--mission: forkliftctl not found at '$forkliftctl' (set \$FORKLIFTCTL)"
fi

tracefs=/sys/kernel/tracing
trace_events=(sched/sched_switch timer/hrtimer_start timer/hrtimer_expire_entry)
trace_mounted=0
trace_saved=""
if [[ -n "$trace_dir" ]]; then
  [[ "$(id -u)" -eq 0 ]] || die 2 "--trace needs root (ftrace)"
  if [[ ! -e "$tracefs/trace" ]]; then
    mount -t tracefs nodev "$tracefs" 2> /dev/null || die 3 "--trace: cannot mount tracefs on $tracefs"
    trace_mounted=1
  fi
  [[ -z "$(cat "$tracefs/set_event")" && "$(cat "$tracefs/current_tracer")" == nop ]] ||
    die 1 "--trace: ftrace is in use (events enabled or a tracer set): not touching it"
  mkdir -p "$trace_dir"
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/latency_check.XXXXXX")"
fd_pid=""
ct_pid=""
trace_restore() {
  [[ -n "$trace_saved" ]] || return 0
  echo 0 > "$tracefs/tracing_on"
  for e in "${trace_events[@]}"; do echo 0 > "$tracefs/events/$e/enable"; done
  echo > "$tracefs/trace"
  read -r clock kb on <<< "$trace_saved"
  echo "$clock" > "$tracefs/trace_clock"
  echo "$kb" > "$tracefs/buffer_size_kb"
  echo "$on" > "$tracefs/tracing_on"
  trace_saved=""
}
cleanup() {
  # Only the two processes this script started, by their pid.
  if [[ -n "$ct_pid" ]] && kill -0 "$ct_pid" 2> /dev/null; then kill "$ct_pid" 2> /dev/null || true; fi
  if [[ -n "$fd_pid" ]] && kill -0 "$fd_pid" 2> /dev/null; then kill "$fd_pid" 2> /dev/null || true; fi
  wait 2> /dev/null || true
  trace_restore || true
  if [[ "$trace_mounted" -eq 1 ]]; then umount "$tracefs" 2> /dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

# The temporary copy: [loop] realtime_priority (--fifo) and --loop overrides; a relative [sim]
# scenario is made absolute, since it is relative to the configuration file's folder. Prints the
# loop's rate (for cyclictest's interval).
run_config="$work/forkliftd.toml"
rate_hz="$(python3 - "$config" "$run_config" "$fifo" "${loop_overrides[@]+"${loop_overrides[@]}"}" << 'PY'
import os, re, sys, tomllib
src, dst, fifo = sys.argv[1], sys.argv[2], int(sys.argv[3])
overrides = dict(o.split("=", 1) for o in sys.argv[4:])
if fifo:
    overrides["realtime_priority"] = str(fifo)
base = os.path.dirname(os.path.abspath(src))
lines = open(src).read().splitlines()
out, table, seen_loop, done = [], None, False, set()
def flush_loop():
    for k, v in overrides.items():
        if k not in done:
            out.append(f"{k} = {v}")
            done.add(k)
for line in lines:
    m = re.match(r"\s*\[([^\]]+)\]", line)
    if m:
        if table == "loop":
            flush_loop()
        table = m.group(1).strip()
        seen_loop |= table == "loop"
        out.append(line)
        continue
    kv = re.match(r"\s*([A-Za-z0-9_]+)\s*=\s*(.*)", line)
    if table == "loop" and kv and kv.group(1) in overrides:
        out.append(f"{kv.group(1)} = {overrides[kv.group(1)]}")
        done.add(kv.group(1))
        continue
    if table == "sim" and kv and kv.group(1) == "scenario":
        v = re.match(r'"([^"]*)"', kv.group(2))
        if v and v.group(1) and not v.group(1).startswith("/"):
            line = f'scenario = "{os.path.join(base, v.group(1))}"'
    out.append(line)
if table == "loop":
    flush_loop()
if not seen_loop and overrides:
    out.insert(0, "[loop]")
    for i, (k, v) in enumerate(overrides.items()):
        out.insert(1 + i, f"{k} = {v}")
    out.insert(1 + len(overrides), "")
open(dst, "w").write("\n".join(out) + "\n")
print(tomllib.load(open(dst, "rb")).get("loop", {}).get("rate_hz", 100))
PY
)"
interval_us="$(python3 -c "print(round(1e6 / float('$rate_hz')))")"

ct_policy=(--policy=other)
[[ "$fifo" -gt 0 ]] && ct_policy=(--policy=fifo -p "$fifo")
ct_align=()
[[ "$ct_offset" != none ]] && ct_align=(--secaligned "$ct_offset")

if [[ -n "$trace_dir" ]]; then
  # buffer_size_kb reads "7 (expanded: 1408)" before the first resize: the second is the size.
  trace_saved="$(sed 's/.*\[\(.*\)\].*/\1/' "$tracefs/trace_clock") $(sed 's/.*expanded: *\([0-9]*\).*/\1/' "$tracefs/buffer_size_kb") $(cat "$tracefs/tracing_on")"
  echo 0 > "$tracefs/tracing_on"
  echo mono > "$tracefs/trace_clock"  # CLOCK_MONOTONIC: hrtimer deadlines compare directly
  echo 65536 > "$tracefs/buffer_size_kb"
  echo > "$tracefs/trace"
  for e in "${trace_events[@]}"; do echo 1 > "$tracefs/events/$e/enable"; done
  echo 1 > "$tracefs/tracing_on"
fi

machine_before="$(cut -d' ' -f1-4 /proc/loadavg)"
grep '^cpu ' /proc/stat > "$work/stat.before"
# Its own socket, so it never meets another forkliftd (or the lead's) on the default path.
export FORKLIFTD_SOCKET="$work/forkliftd.sock"
# Each in a session of its own (setsid), as a service is: with sched_autogroup the kernel shares
# the CPU between sessions first, so neither gets the other's share (or its threads' competition).
setsid "$forkliftd" --config "$run_config" --run-for "${seconds}s" --stats-json "$work/stats.json" \
  > "$work/forkliftd.log" 2>&1 &
fd_pid=$!

# cyclictest starts when forkliftd's loop does (device set-up is not loop time) and runs as long.
waited=0
until grep -q "loop at" "$work/forkliftd.log" 2> /dev/null; do
  if ! kill -0 "$fd_pid" 2> /dev/null; then
    cat "$work/forkliftd.log" >&2
    die 1 "forkliftd ended before its loop started"
  fi
  sleep 0.05
  waited=$((waited + 1))
  [[ "$waited" -lt 1200 ]] || die 1 "forkliftd's loop did not start within 60 s"
done
setsid "$cyclictest" -t1 -i"$interval_us" -D"$seconds" -q --default-system "${ct_policy[@]}" \
  "${ct_align[@]+"${ct_align[@]}"}" -h 200000 --histfile="$work/cyclictest.hist" \
  > "$work/cyclictest.log" 2>&1 &
ct_pid=$!
sleep 1
mission_reply=""
if [[ -n "$mission" ]]; then
  # shellcheck disable=SC2086  # ARGS are words for forkliftctl
  if mission_reply="$("$forkliftctl" --socket "$FORKLIFTD_SOCKET" $mission 2>&1)"; then
    mission_reply="accepted"
  else
    echo "latency_check: forkliftctl $mission failed: $mission_reply" >&2
    mission_reply="refused: $(tail -1 <<< "$mission_reply")"
  fi
fi
sleep 0.5
# Thread names and ids: the loop thread is named fl-loop (a build whose deadlines are on the grid
# of whole periods); cyclictest's measuring thread is its newest.
for t in /proc/"$fd_pid"/task/*; do echo "$(basename "$t") $(cat "$t/comm" 2> /dev/null)"; done \
  > "$work/fd_tasks" 2> /dev/null || true
ls /proc/"$ct_pid"/task > "$work/ct_tasks" 2> /dev/null || true
loop_named=0
grep -q " fl-loop$" "$work/fd_tasks" && loop_named=1

ct_rc=0
wait "$ct_pid" || ct_rc=$?
ct_pid=""
fd_rc=0
wait "$fd_pid" || fd_rc=$?
fd_pid=""
machine_after="$(cut -d' ' -f1-4 /proc/loadavg)"
grep '^cpu ' /proc/stat > "$work/stat.after"
if [[ -n "$trace_dir" ]]; then
  echo 0 > "$tracefs/tracing_on"
  cat "$tracefs/trace" > "$trace_dir/trace.txt"
  cp "$work/fd_tasks" "$trace_dir/forkliftd_tasks.txt"
  cp "$work/ct_tasks" "$trace_dir/cyclictest_tasks.txt"
  trace_restore
fi

if [[ "$ct_rc" -ne 0 || ! -s "$work/cyclictest.hist" ]]; then
  cat "$work/cyclictest.log" >&2
  die 1 "cyclictest failed (exit $ct_rc)"
fi
if [[ "$fd_rc" -ne 0 || ! -s "$work/stats.json" ]]; then
  tail -20 "$work/forkliftd.log" >&2
  die 1 "forkliftd failed (exit $fd_rc)"
fi
rt_line="$(grep -m1 "loop at" "$work/forkliftd.log" | sed 's/.*\] //; s/^info //')"
mission_note="no mission"
[[ -n "$mission" ]] && mission_note="mission: forkliftctl $mission -> $mission_reply"
if [[ "$ct_offset" == none ]]; then
  phase="cyclictest at a free phase"
elif [[ "$loop_named" -eq 1 ]]; then
  phase="cyclictest ${ct_offset} us after the loop's grid"
else
  phase="cyclictest on a ${interval_us} us grid + ${ct_offset} us, but this forkliftd has no fl-loop thread (older build: free phase)"
fi

python3 - "$work/stats.json" "$work/cyclictest.hist" "$out" "$label" "$config" "$seconds" \
  "$fifo" "$machine_before" "$machine_after" "$rt_line" "$repo_root" "$work" "$phase" \
  "$ct_offset" "$interval_us" "$mission_note" "${loop_overrides[@]+"${loop_overrides[@]}"}" << 'PY'
import json, os, platform, re, subprocess, sys
(stats_path, hist_path, out, label, config, seconds, fifo, before, after, rt_line,
 repo, work, phase, ct_offset, interval_us, mission) = sys.argv[1:17]
overrides = sys.argv[17:]
s = json.load(open(stats_path))
hist, summary = {}, {}
for line in open(hist_path):
    m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
    if m:
        if int(m.group(2)):
            hist[int(m.group(1))] = int(m.group(2))
        continue
    m = re.match(r"^# (Total|Min Latencies|Avg Latencies|Max Latencies|Histogram Overflows):\s*(\d+)", line)
    if m:
        summary[m.group(1)] = int(m.group(2))
total = summary.get("Total", sum(hist.values()))
overflows = summary.get("Histogram Overflows", 0)
def pct(p):
    rank, acc = p / 100.0 * total, 0
    for us in sorted(hist):
        acc += hist[us]
        if acc >= rank:
            return us
    return summary.get("Max Latencies")  # the rank is in the overflow bucket
ct = {"cycles": total, "interval_us": int(interval_us), "min_us": summary.get("Min Latencies"),
      "avg_us": summary.get("Avg Latencies"), "max_us": summary.get("Max Latencies"),
      "p50_us": pct(50), "p99_us": pct(99), "overflows": overflows,
      "over_1ms": sum(n for us, n in hist.items() if us > 1000) + overflows,
      "over_5ms": sum(n for us, n in hist.items() if us > 5000) + overflows,
      "offset_after_loop_us": None if ct_offset == "none" else int(ct_offset)}
w, e = s["wake_lateness_us"], s["exec_us"]
# The loop's histogram has 1-2-5 bucket bounds: "later than 1 ms" and "than 5 ms" are exact.
def later_than(limit):
    return sum(b["count"] for b in s["wake_lateness_histogram"]
               if b["le_us"] == "inf" or b["le_us"] > limit)
fd = {"cycles": s["cycles"], "overruns": s["overruns"], "skipped_cycles": s["skipped_cycles"],
      "overrun_pct": 100.0 * s["overruns"] / max(1, s["cycles"]),
      "loop_heap_allocations": s["loop_heap_allocations"],
      "wake_p50_us": w["p50"], "wake_p99_us": w["p99"], "wake_max_us": w["max"],
      "wake_mean_us": w["mean"], "exec_p50_us": e["p50"], "exec_p99_us": e["p99"],
      "exec_max_us": e["max"], "over_1ms": later_than(1000), "over_5ms": later_than(5000),
      "rt": rt_line}
ratio = fd["wake_max_us"] / ct["max_us"] if ct["max_us"] else None
def git(*a):
    try:
        return subprocess.run(["git", "-C", repo, *a], capture_output=True, text=True,
                              check=True).stdout.strip()
    except Exception:
        return None
def first(path, key):
    try:
        for line in open(path):
            if line.startswith(key):
                return line.split(":", 1)[1].strip()
    except OSError:
        return None
# /proc/stat "cpu" line, in USER_HZ ticks: user nice system idle iowait irq softirq steal
c0, c1 = ([int(x) for x in open(f"{work}/stat.{w}").read().split()[1:9]] for w in ("before", "after"))
dt = [b - a for a, b in zip(c0, c1)]
hz = os.sysconf("SC_CLK_TCK")
busy_pct = round(100.0 * (sum(dt) - dt[3] - dt[4]) / max(1, sum(dt)), 1)
steal_ms = round(1000.0 * dt[7] / hz)
machine = {"nproc": os.cpu_count(), "kernel": platform.release(), "kernel_version": platform.version(),
           "cpu": first("/proc/cpuinfo", "model name"),
           "preempt_rt": os.path.exists("/sys/kernel/realtime"),
           "loadavg_before": before, "loadavg_after": after,
           "cpu_busy_pct_during_run": busy_pct, "steal_ms_during_run": steal_ms}
result = {"label": label, "config": config, "duration_s": int(seconds), "fifo_priority": int(fifo),
          "loop_overrides": overrides, "phase": phase, "mission": mission, "commit": git("rev-parse", "--short", "HEAD"),
          "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
          "forkliftd": fd, "cyclictest": ct, "max_ratio": ratio, "machine": machine}
f = lambda v: "-" if v is None else (f"{v:.0f}" if isinstance(v, float) else str(v))
print(f"latency_check {label or ''}: {os.path.basename(config)}, {seconds} s, "
      f"{'SCHED_FIFO ' + fifo if int(fifo) else 'SCHED_OTHER'}"
      f"{', ' + ' '.join(overrides) if overrides else ''}; {machine['nproc']} CPUs, "
      f"kernel {machine['kernel']}, load {before} -> {after}, CPUs {busy_pct:.0f} % busy, "
      f"steal {steal_ms} ms")
print(f"  forkliftd  {rt_line}")
print(f"  {phase}; {mission}")
overruns = f"{fd['overruns']} ({fd['overrun_pct']:.2f}%)"
print(f"| {'':10} | {'p50 us':>7} | {'p99 us':>7} | {'max us':>7} | {'min/avg us':>10} | "
      f"{'cycles':>6} | {'overruns':>9} | {'loop allocs':>11} |")
print(f"|{'-'*12}|{'-'*9}|{'-'*9}|{'-'*9}|{'-'*12}|{'-'*8}|{'-'*11}|{'-'*13}|")
print(f"| {'forkliftd':10} | {f(fd['wake_p50_us']):>7} | {f(fd['wake_p99_us']):>7} | "
      f"{f(fd['wake_max_us']):>7} | {'- / ' + f(fd['wake_mean_us']):>10} | {fd['cycles']:>6} | "
      f"{overruns:>9} | {fd['loop_heap_allocations']:>11} |")
print(f"| {'cyclictest':10} | {f(ct['p50_us']):>7} | {f(ct['p99_us']):>7} | {f(ct['max_us']):>7} | "
      f"{f(ct['min_us']) + ' / ' + f(ct['avg_us']):>10} | {ct['cycles']:>6} | {'-':>9} | {'-':>11} |")
print(f"wake-ups later than 1 ms / 5 ms: forkliftd {fd['over_1ms']} / {fd['over_5ms']}, "
      f"cyclictest {ct['over_1ms']} / {ct['over_5ms']}")
print(f"max ratio forkliftd / cyclictest: {ratio:.2f}" if ratio else "max ratio: -")
if out:
    with open(out, "w") as o:
        json.dump(result, o, indent=2)
        o.write("\n")
PY

[[ -n "$trace_dir" ]] || exit 0
python3 - "$trace_dir" "$work/fd_tasks" "$work/ct_tasks" << 'PY' | tee "$trace_dir/analysis.txt"
# Every wake-up of the loop thread and of cyclictest's measuring thread, from ftrace: deadline
# (hrtimer_start softexpires, the time asked of clock_nanosleep) -> timer expiry
# (hrtimer_expire_entry) -> on the CPU (sched_switch in) -> the next sleep armed (end of work).
# "dark": the longest stretch in which a CPU had no event at all although it was not idle; a busy
# CPU ticks every 1/HZ, so a dark stretch is time the vCPU did not run (or ran with interrupts off).
import bisect, collections, re, sys
d, fd_tasks, ct_tasks = sys.argv[1:4]
tasks = {int(l.split()[0]): l.split()[1] for l in open(fd_tasks) if len(l.split()) == 2}
loop = next((t for t, c in tasks.items() if c == "fl-loop"), None)
ct_ids = sorted(int(x) for x in open(ct_tasks).read().split())
ct = ct_ids[-1] if ct_ids else None
if loop is None or ct is None:
    sys.exit("trace: no fl-loop thread (older forkliftd) or no cyclictest thread: no analysis")
label = {t: f"forkliftd:{c}" for t, c in tasks.items()}
label[loop] = "LOOP"
label[ct] = "CYCLICTEST"
rx = re.compile(r"^\s*(.+?)-(\d+)\s+\[(\d+)\]\s+\S+\s+([\d.]+): (\w+): (.*)$")
sw = re.compile(r"prev_pid=(\d+) .*==> next_comm=(.*?) next_pid=(\d+)")
evtimes = collections.defaultdict(list)
runlog = collections.defaultdict(list)  # cpu -> [(start, end, pid)]
cur, names, state = {}, {}, {}
wakes = {loop: [], ct: []}
for line in open(f"{d}/trace.txt"):
    m = rx.match(line)
    if not m:
        continue
    _, p, cpu, ts, name, rest = m.groups()
    p, cpu, ts = int(p), int(cpu), float(ts)
    evtimes[cpu].append(ts)
    if name == "hrtimer_start" and p in wakes and "hrtimer_wakeup" in rest:
        if p in state and "on" in state[p]:
            st = state.pop(p)
            st["off"] = ts
            wakes[p].append(st)
        t = re.search(r"hrtimer=(\S+) .*softexpires=(\d+)", rest)
        state[p] = {"timer": t.group(1), "deadline": int(t.group(2)) * 1e-9}
    elif name == "hrtimer_expire_entry":
        t = re.search(r"hrtimer=(\S+)", rest).group(1)
        for st in state.values():
            if st["timer"] == t and "expire" not in st:
                st["expire"], st["expire_cpu"] = ts, cpu
    elif name == "sched_switch":
        s = sw.search(rest)
        nxt = int(s.group(3))
        names.setdefault(nxt, s.group(2))
        if cpu in cur:
            runlog[cpu].append((cur[cpu][1], ts, cur[cpu][0]))
        cur[cpu] = (nxt, ts)
        if nxt in state and "expire" in state[nxt] and "on" not in state[nxt]:
            state[nxt]["on"], state[nxt]["cpu"] = ts, cpu
starts = {c: [r[0] for r in runlog[c]] for c in runlog}
def who(p):
    return label.get(p, names.get(p, str(p)))
def held(cpu, a, b):
    """who ran on cpu in [a, b], seconds each"""
    share = collections.Counter()
    j = max(0, bisect.bisect_left(starts.get(cpu, []), a) - 1)
    while j < len(runlog[cpu]) and runlog[cpu][j][0] < b:
        s, e, p = runlog[cpu][j]
        o = min(e, b) - max(s, a)
        if o > 0:
            share[who(p)] += o
        j += 1
    return share
def dark(cpu, a, b):
    t = evtimes[cpu]
    pts = [a] + t[bisect.bisect_left(t, a):bisect.bisect_right(t, b)] + [b]
    return max(y - x for x, y in zip(pts, pts[1:]))
def q(v, p):
    return v[min(len(v) - 1, int(len(v) * p))] if v else float("nan")
ms = lambda x: f"{x * 1e3:.2f}"
print(f"trace: loop thread {loop}, cyclictest thread {ct}; "
      f"{sum(len(v) for v in evtimes.values())} events on {len(evtimes)} CPUs")
for tid in (loop, ct):
    w = [x for x in wakes[tid] if "on" in x]
    if not w:
        continue
    parts = (("deadline -> timer expiry", lambda x: x["expire"] - x["deadline"]),
             ("expiry -> on a CPU (queued)", lambda x: x["on"] - x["expire"]),
             ("on the CPU (its work)", lambda x: x["off"] - x["on"]),
             ("deadline -> work done", lambda x: x["off"] - x["deadline"]))
    print(f"\n{label[tid]}: {len(w)} wake-ups          p50 us   p99 us    max us")
    for n, fn in parts:
        v = sorted(fn(x) * 1e6 for x in w)
        print(f"  {n:28} {q(v, .5):7.0f} {q(v, .99):8.0f} {v[-1]:9.0f}")
    late = [x for x in w if x["off"] - x["deadline"] > 1e-3]
    dark_s = timer_s = 0.0
    queued = collections.Counter()
    for x in late:
        tl = x["expire"] - x["deadline"]
        if tl > 0.5e-3 and dark(x["expire_cpu"], x["deadline"], x["expire"]) > 0.8 * tl:
            dark_s += tl
        else:
            timer_s += tl
        for k, v in held(x["cpu"], x["expire"], x["on"]).items():
            queued["forkliftd's other threads" if k.startswith("forkliftd:") else k] += v
    tot = sum(x["off"] - x["deadline"] for x in late)
    print(f"  {len(late)} wake-ups later than 1 ms, {ms(tot)} ms late in all: timer expired late on a "
          f"dark CPU {ms(dark_s)} ms, timer late otherwise {ms(timer_s)} ms, queued behind: " +
          ", ".join(f"{k} {ms(v)}" for k, v in queued.most_common(6)))
    for x in sorted(late, key=lambda x: x["deadline"] - x["off"])[:5]:
        a, b = x["deadline"], x["off"]
        print(f"   @{a:.3f}: {ms(b - a)} ms = timer {ms(x['expire'] - a)} + queued "
              f"{ms(x['on'] - x['expire'])} + work {ms(b - x['on'])} (cpu{x['expire_cpu']} -> cpu{x['cpu']})")
        for c in sorted(runlog):
            print(f"       cpu{c}: dark {ms(dark(c, a, b))} ms; held by " +
                  ", ".join(f"{k} {ms(v)}" for k, v in held(c, a, b).most_common(4)))
# Dark stretches over the whole run: > 1.5 ticks (6 ms at HZ=250) without an event on a CPU that
# was running something, and the phase of their ends on a 100 ms grid (host CPU-bandwidth periods
# end on such a grid: every vCPU resumes at the same phase).
gaps = []
for c, t in evtimes.items():
    busy = {}  # the task current on c at each event time: from the runlog
    st = starts.get(c, [])
    for a, b in zip(t, t[1:]):
        if b - a > 0.006:
            j = bisect.bisect_right(st, a) - 1
            if j >= 0 and runlog[c][j][2] != 0:
                gaps.append((a, b, c))
if gaps:
    ends = collections.Counter(round((b % 0.1) * 1e3) for a, b, c in gaps)
    top, n = ends.most_common(1)[0]
    both = sum(1 for a, b, c in gaps
               if any(min(b, y) - max(a, x) > 0.5 * (b - a) for x, y, k in gaps if k != c))
    print(f"\ndark stretches > 6 ms on a busy CPU: {len(gaps)} ({both} overlapping one on another CPU), "
          f"longest {ms(max(b - a for a, b, c in gaps))} ms, {ms(sum(b - a for a, b, c in gaps))} ms in all; "
          f"{n} of them end at the same phase of a 100 ms grid ({top} ms +- 0.5)")
else:
    print("\ndark stretches > 6 ms on a busy CPU: none")
PY
