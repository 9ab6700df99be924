#!/usr/bin/env bash
# Runs commands inside a User-Mode Linux kernel that has SocketCAN, with vcan0 up.
# The host's root filesystem is the guest's (hostfs), so build paths are the same inside.
#
#   run_in_uml.sh [options] [COMMAND [ARGS...]]
#     --sh SNIPPET     run a bash snippet after COMMAND (repeatable, run in order)
#     --timeout SEC    kill the UML kernel after SEC seconds (default 120)
#     --mem SIZE       guest memory (default 512M)
#     --keep           keep the work directory (console log, init script) for inspection
#
# Each step runs in the caller's working directory with the caller's FORKLIFT_* and GTEST_*
# variables. The first step that fails stops the run; the script exits with its status (0 when all
# pass), 124 when UML timed out, 125 when the guest never reported a status, 77 when UML is missing
# (ctest SKIP_RETURN_CODE). See tests/kernel/README.md.
set -euo pipefail

timeout_s=120
mem=512M
keep=0
snippets=()
cmd=()
while (($#)); do
  case "$1" in
    --sh) snippets+=("$2"); shift 2 ;;
    --timeout) timeout_s="$2"; shift 2 ;;
    --mem) mem="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    --) shift; cmd=("$@"); break ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) cmd=("$@"); break ;;
  esac
done
if ((${#cmd[@]} == 0 && ${#snippets[@]} == 0)); then
  echo "run_in_uml.sh: nothing to run (give a command or --sh SNIPPET)" >&2
  exit 2
fi

uml=$(command -v linux.uml || true)
if [[ -z "$uml" ]]; then
  echo "run_in_uml.sh: linux.uml not found (apt-get install user-mode-linux)" >&2
  exit 77
fi
moddirs=(/usr/lib/uml/modules/*/kernel)
if [[ ! -d "${moddirs[0]}" ]]; then
  echo "run_in_uml.sh: no UML modules under /usr/lib/uml/modules" >&2
  exit 77
fi

# Not under a tmpfs the guest mounts: the guest writes its status and output here through hostfs.
work=$(mktemp -d "${TMPDIR:-/tmp}/forklift-uml.XXXXXX")
chmod 755 "$work"
cleanup() { if ((keep == 0)); then rm -rf "$work"; else echo "run_in_uml.sh: kept $work" >&2; fi; }
trap cleanup EXIT

# The generated init: PID 1 of the guest. It must never exit (the guest kernel would panic), so
# every path ends in a power-off.
{
  echo '#!/bin/bash'
  echo 'export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin'
  printf 'export HOME=%q\n' "${HOME:-/root}"
  while IFS='=' read -r name _; do
    printf 'export %s=%q\n' "$name" "${!name}"
  done < <(env | grep -E '^(FORKLIFT|GTEST)_[A-Za-z0-9_]*=' || true)
  printf 'work=%q\n' "$work"
  printf 'cwd=%q\n' "$PWD"
  cat <<'INIT'
status=125
finish() {
  echo "$status" > "$work/status"
  sync
  poweroff -f >/dev/null 2>&1 || echo o > /proc/sysrq-trigger
  sleep 10
}
trap finish EXIT
exec >"$work/output" 2>&1
mount -t proc proc /proc
mount -t sysfs sys /sys
# The host's /run is not the guest's business.
mount -t tmpfs tmpfs /run
M=/usr/lib/uml/modules/$(uname -r)/kernel
for mod in net/can/can.ko net/can/can-raw.ko net/can/can-bcm.ko drivers/net/can/dev/can-dev.ko \
           drivers/net/can/vcan.ko; do
  if ! insmod "$M/$mod"; then echo "run_in_uml.sh: insmod $M/$mod failed"; exit; fi
done
# Optional: a token-bucket qdisc lets tests fill a transmit queue (vcan has none of its own).
insmod "$M/net/sched/sch_tbf.ko" 2>/dev/null || true
ip link set lo up
if ! { ip link add dev vcan0 type vcan && ip link set up vcan0; }; then
  echo "run_in_uml.sh: cannot create vcan0"; exit
fi
cd "$cwd"
status=0
INIT
  if ((${#cmd[@]})); then
    printf 'echo %q\n' "+ ${cmd[*]}"
    printf '%q ' "${cmd[@]}"
    printf '\nstatus=$?; if ((status != 0)); then exit; fi\n'
  fi
  for s in "${snippets[@]}"; do
    printf 'echo "+ (snippet)"\n( %s\n)\nstatus=$?; if ((status != 0)); then exit; fi\n' "$s"
  done
} >"$work/init"
chmod 755 "$work/init"

umid="forklift-$$-${RANDOM}"
# The whole guest runs in a few host processes: beside two builds (CI) at normal priority it got
# so little CPU that one 10 ms loop cycle of the daemon inside took 0.67 s and the test failed on
# starvation. Run as root, the guest gets a larger share (nice -15: about 30 times a build's).
priority=()
if [[ $(id -u) -eq 0 ]]; then priority=(nice -n -15); fi
set +e
timeout --kill-after=5 "$timeout_s" "${priority[@]}" "$uml" mem="$mem" umid="$umid" uml_dir="$work" \
  rootfstype=hostfs rootflags=/ rw init="$work/init" quiet con=null con0=null,fd:1 \
  </dev/null >"$work/console" 2>&1
uml_rc=$?
set -e

[[ -f "$work/output" ]] && cat "$work/output"
if ((uml_rc == 124 || uml_rc == 137)); then
  echo "run_in_uml.sh: UML did not finish within ${timeout_s} s; console:" >&2
  tail -n 30 "$work/console" >&2
  exit 124
fi
if [[ ! -s "$work/status" ]]; then
  echo "run_in_uml.sh: the guest reported no status (UML exit $uml_rc); console:" >&2
  tail -n 30 "$work/console" >&2
  exit 125
fi
status=$(<"$work/status")
if ((status == 125)); then
  echo "run_in_uml.sh: guest setup failed; console:" >&2
  tail -n 30 "$work/console" >&2
fi
exit "$status"
