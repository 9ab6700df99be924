#!/usr/bin/env python3
"""Runs the aarch64 build's tests in an initramfs-only arm64 guest: one qemu-system-aarch64 boot
(no disk, no network, no KVM) for all of them, results read back from the serial console.

  tools/arm64_guest_tests.py [--build build/aarch64] [--sysroot ROOT] [--run-for 10s]
                             [--stats-json FILE] [--filter REGEX] [--keep DIR]

The guest's root is a cpio archive made here: busybox (static, from the arm64 root), the dynamic
loader and every shared library the test binaries need (their DT_NEEDED closure, from the arm64
root made by `tools/setup.sh --cross-arm64`), every executable of the build at its own absolute
path (the process tests start forkliftd and forkliftctl by those paths) and the source tree's
tracked files at theirs (configurations, scenarios, scan files, the DBC). The tests are ctest's
own list (`ctest --show-only=json-v1`), each binary run once with a filter of its selected tests,
its ctest environment and working directory. What cannot run there is left out by label or
name below, each with its reason, and counted.

After the tests the guest runs `forkliftd --run-for` on config/sim.toml and prints its loop
statistics (recorded with --stats-json, not asserted: an emulated CPU says nothing about timing).
Exit status 0 only if every selected test passed and the summary arrived.
"""
import argparse
import gzip
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import time

# Labels whose tests need what the guest has not: a kernel with CAN inside UML, the package
# tools, a booted systemd, or minutes of CPU (the campaigns run on the amd64 release build).
EXCLUDED_LABELS = {
    "kernel": "User-Mode Linux inside the guest",
    "package": "dpkg-deb, cpack and lintian",
    "vm": "a second emulator inside the guest",
    "systemd": "systemd-analyze",
    "campaign": "whole-mission campaigns: minutes natively, far more emulated; run on amd64",
}
# Tests that start host programs the busybox guest does not have (by test name).
EXCLUDED_NAMES = {
    r"^PeerCredentials\.": "useradd and groupadd (the shadow tools)",
    # forkliftd and its simulated devices as processes, judged against the daemon's own
    # wall-clock deadlines (100 ms command timeout, 75 ms LIDAR freshness, the recorder keeping
    # up with three LIDARs). In the emulated guest their threads wait seconds for the CPU (2-16 s
    # measured), so a run is starved, not wrong, and fails after its three attempts on some
    # boots even with the host idle. They run natively in the ASan, TSan and release stages; the
    # guest still runs the daemon itself (forkliftd --run-for, below).
    r"^DaemonProcess\.": "the daemon's wall-clock deadlines on an emulated CPU (run natively)",
}
# Test binaries that do (by file name).
EXCLUDED_BINARIES = {
    "interop_pymodbus": "python3 with pymodbus",
}
BUSYBOX_APPLETS = ["sh", "mount", "mkdir", "cat", "echo", "poweroff", "timeout", "ip", "ls",
                   "rm", "sleep", "env", "uname", "sync", "date", "cp", "ln", "chmod", "grep",
                   "sed", "head", "tail", "wc", "true", "false", "test", "["]


def elf_machine(path):
    """'aarch64', 'x86-64', ... for an ELF file, None otherwise."""
    try:
        with open(path, "rb") as f:
            head = f.read(20)
    except OSError:
        return None
    if head[:4] != b"\x7fELF":
        return None
    machine = int.from_bytes(head[18:20], "little")
    return {183: "aarch64", 62: "x86-64"}.get(machine, str(machine))


def needed(path):
    out = subprocess.run(["readelf", "-d", path], capture_output=True, text=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)


def library_closure(binaries, sysroot):
    """Every shared library the binaries need, as paths inside the root (symlinks resolved)."""
    dirs = ["lib/aarch64-linux-gnu", "usr/lib/aarch64-linux-gnu", "lib", "usr/lib"]
    found = {}
    pending = list(binaries)
    while pending:
        for name in needed(pending.pop()):
            if name in found:
                continue
            for d in dirs:
                candidate = os.path.join(sysroot, d, name)
                if os.path.exists(candidate):
                    found[name] = (d, candidate)
                    pending.append(candidate)
                    break
            else:
                raise SystemExit(f"{name} not found in {sysroot}")
    return found


def select_tests(build):
    listing = json.loads(subprocess.check_output(
        ["ctest", "--test-dir", build, "--show-only=json-v1"], text=True))
    selected, left_out = {}, []
    for t in listing["tests"]:
        props = {p["name"]: p["value"] for p in t.get("properties", [])}
        labels = props.get("LABELS", [])
        reason = next((EXCLUDED_LABELS[l] for l in labels if l in EXCLUDED_LABELS), None)
        if reason is None:
            reason = next((r for pat, r in EXCLUDED_NAMES.items() if re.search(pat, t["name"])),
                          None)
        command = [c for c in t.get("command", []) if c]
        # The emulator prefix (qemu-aarch64-static -L ROOT) is for the host; the guest runs the
        # binary itself.
        binary = next((c for c in command if elf_machine(c) == "aarch64"), None)
        if reason is None and binary is None:
            reason = "not an arm64 executable: " + " ".join(command[:2])
        if reason is None:
            reason = EXCLUDED_BINARIES.get(os.path.basename(binary))
        if reason is not None:
            left_out.append((t["name"], reason))
            continue
        args = command[command.index(binary) + 1:]
        filt = next((a.split("=", 1)[1] for a in args if a.startswith("--gtest_filter=")), None)
        entry = selected.setdefault(binary, {
            "filters": [], "env": props.get("ENVIRONMENT", []),
            "cwd": props.get("WORKING_DIRECTORY", os.path.dirname(binary)),
            "timeout": float(props.get("TIMEOUT", 600))})
        entry["filters"].append(filt if filt else t["name"])
        entry["timeout"] = max(entry["timeout"], float(props.get("TIMEOUT", 600)))
    return selected, left_out


def shell_quote(s):
    return "'" + s.replace("'", "'\\''") + "'"


def init_script(selected, source, run_for, forkliftd):
    lines = [
        "#!/bin/sh",
        "mount -t proc proc /proc",
        "mount -t sysfs sysfs /sys",
        "mount -t devtmpfs devtmpfs /dev",
        "mkdir -p /dev/pts /dev/shm",
        "mount -t devpts devpts /dev/pts",
        "mount -t tmpfs tmpfs /dev/shm",
        # The initramfs root is already writable memory: /tmp stays a plain folder of it, since
        # a tmpfs mounted there would hide a build tree that lives under /tmp (a clone in /tmp).
        "mkdir -p /tmp",
        "chmod 1777 /tmp",
        "mount -t tmpfs tmpfs /run",
        "ip link set lo up",
        "export HOME=/root PATH=/bin",
        'echo "ARM64 begin: $(uname -srm), $(cat /proc/cpuinfo | grep -c ^processor) CPUs"',
    ]
    for binary, entry in sorted(selected.items()):
        env = " ".join(shell_quote(e) for e in entry["env"])
        filt = ":".join(entry["filters"])
        # Each marker carries the guest's uptime, so the report can say where the time went.
        lines += [
            "read up idle < /proc/uptime",
            f"echo \"ARM64BINARY {binary} {len(entry['filters'])} $up\"",
            f"cd {shell_quote(entry['cwd'])}",
            f"env {env} timeout {int(entry['timeout'] * 4)} {shell_quote(binary)} "
            f"--gtest_brief=1 --gtest_color=no --gtest_filter={shell_quote(filt)} 2>&1",
            "rc=$?",
            "read up idle < /proc/uptime",
            "echo \"ARM64EXIT $rc $up\"",
        ]
    if run_for and forkliftd:
        lines += [
            f"cd {shell_quote(source)}",
            f"echo 'ARM64RUN {forkliftd} --config config/sim.toml --run-for {run_for}'",
            f"{shell_quote(forkliftd)} --config config/sim.toml --run-for {run_for} "
            "--stats-json /tmp/stats.json --log-level warn 2>&1",
            "echo \"ARM64RUNEXIT $?\"",
            "echo ARM64STATS-BEGIN; cat /tmp/stats.json; echo; echo ARM64STATS-END",
        ]
    lines += ["echo ARM64 done", "sync", "poweroff -f"]
    return "\n".join(lines) + "\n"


def make_cpio(root, out):
    # newc archive through the host's cpio (Debian's cpio, part of the initramfs tools).
    files = subprocess.check_output(["find", "."], cwd=root, text=True)
    with open(out, "wb") as raw:
        with gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=1) as gz:
            proc = subprocess.run(["cpio", "-o", "-H", "newc", "--quiet"], cwd=root,
                                  input=files.encode(), stdout=subprocess.PIPE, check=True)
            gz.write(proc.stdout)


def parse(serial, selected):
    """(passed, skipped, failed, failures, finished) from the guest's console text. A test that
    skips itself (GTEST_SKIP, e.g. a read-only directory test run as root) is counted as ctest
    counts it: reported, not failed."""
    passed = skipped = failed = 0
    failures = []
    durations = {}  # binary -> seconds in the guest
    current = None
    serial = re.sub(r"\x1b\[[0-9;]*m", "", serial)  # colour, should a binary still use it
    for line in serial.splitlines():
        m = re.match(r"ARM64BINARY (\S+) (\d+)(?: ([\d.]+))?", line)
        if m:
            current = {"binary": m.group(1), "count": int(m.group(2)), "passed": 0,
                       "skipped": 0, "failed": [], "start": float(m.group(3) or "nan")}
            continue
        if current is None:
            continue
        m = re.match(r"\[  PASSED  \] (\d+) tests?\.", line)
        if m:
            current["passed"] = int(m.group(1))
        m = re.match(r"\[  SKIPPED \] (\d+) tests?[.,]", line)
        if m:
            current["skipped"] = int(m.group(1))
        m = re.match(r"\[  FAILED  \] (\S+\.\S+)", line)
        if m and m.group(1) not in current["failed"]:
            current["failed"].append(m.group(1))
        m = re.match(r"ARM64EXIT (\d+)(?: ([\d.]+))?", line)
        if m:
            rc = int(m.group(1))
            durations[os.path.basename(current["binary"])] = \
                float(m.group(2) or "nan") - current["start"]
            ran = current["passed"] + current["skipped"] + len(current["failed"])
            missing = current["count"] - ran
            passed += current["passed"]
            skipped += current["skipped"]
            failed += len(current["failed"]) + max(missing, 0)
            for name in current["failed"]:
                failures.append(f"{name} ({os.path.basename(current['binary'])})")
            if missing > 0 or (rc != 0 and not current["failed"]):
                failures.append(f"{os.path.basename(current['binary'])}: exit {rc}, "
                                f"{ran} of {current['count']} tests reported")
            current = None
    return passed, skipped, failed, failures, durations, "ARM64 done" in serial


def report(serial, selected, total, where):
    """Prints ctest-style counts from a console log; 0 when every selected test passed."""
    passed, skipped, failed, failures, durations, finished = parse(serial, selected)
    timed = sorted(((t, b) for b, t in durations.items() if t == t), reverse=True)
    if timed:
        print("guest seconds by binary: " + ", ".join(f"{b} {t:.0f}" for t, b in timed))
    for f in failures:
        print("FAILED " + f)
    print(f"{100 * (passed + skipped) // max(total, 1)}% tests passed, {failed} tests failed out "
          f"of {total}, {skipped} skipped ({where})")
    if not finished:
        print(serial[-3000:])
        print("arm64 guest: the run did not finish")
        return 1
    return 0 if failed == 0 and passed + skipped == total else 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build/aarch64")
    ap.add_argument("--sysroot", default=os.environ.get("FORKLIFT_ARM64_SYSROOT",
                                                        "/var/cache/forklift/arm64-sysroot"))
    ap.add_argument("--run-for", default="10s")
    ap.add_argument("--stats-json", default="")
    ap.add_argument("--filter", default="", help="only binaries whose path matches")
    ap.add_argument("--keep", default="", help="keep the guest's files and console log here")
    ap.add_argument("--timeout", type=int, default=3600)
    # Every feature qemu has, but pointer authentication with its implementation-defined
    # algorithm: the architected QARMA cipher costs the emulator dearly, and Debian's arm64
    # kernel signs its return addresses (CONFIG_ARM64_PTR_AUTH_KERNEL; the user-space binaries
    # here have no PAC instructions). Measured on the core tests' boot: 43 s with "max",
    # 23 s with this, 21 s with cortex-a72 (an ARMv8.0 core, without LSE atomics).
    ap.add_argument("--cpu", default="max,pauth-impdef=on", help="qemu's -cpu for the guest")
    ap.add_argument("--reparse", default="",
                    help="only count the results in this console log of an earlier run")
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    sysroot = os.path.abspath(args.sysroot)
    source = subprocess.check_output(["git", "rev-parse", "--show-toplevel"], text=True).strip()
    for tool in ("qemu-system-aarch64", "cpio", "readelf"):
        if shutil.which(tool) is None:
            raise SystemExit(f"{tool} not found (tools/setup.sh --cross-arm64 installs it)")
    kernels = sorted(f for f in os.listdir(os.path.join(sysroot, "boot"))
                     if f.startswith("vmlinuz-"))
    if not kernels:
        raise SystemExit(f"no arm64 kernel in {sysroot}/boot (tools/setup.sh --cross-arm64)")

    selected, left_out = select_tests(build)
    if args.filter:
        selected = {b: e for b, e in selected.items() if re.search(args.filter, b)}
    total = sum(len(e["filters"]) for e in selected.values())
    if args.reparse:
        serial = open(args.reparse, errors="replace").read().replace("\r", "")
        return report(serial, selected, total, "arm64 guest")
    print(f"arm64 guest: {total} tests in {len(selected)} binaries; {len(left_out)} left out:")
    reasons = {}
    for name, reason in left_out:
        reasons.setdefault(reason, []).append(name)
    for reason, names in reasons.items():
        print(f"  {len(names):4d}  {reason}")

    work = os.path.abspath(args.keep) if args.keep else tempfile.mkdtemp(prefix="forklift-a64-")
    root = os.path.join(work, "root")
    shutil.rmtree(root, ignore_errors=True)
    try:
        for d in ("bin", "proc", "sys", "dev", "tmp", "run", "root", "etc"):
            os.makedirs(os.path.join(root, d), exist_ok=True)
        shutil.copy2(os.path.join(sysroot, "bin", "busybox"), os.path.join(root, "bin"))
        for applet in BUSYBOX_APPLETS:
            os.symlink("busybox", os.path.join(root, "bin", applet))
        open(os.path.join(root, "etc", "passwd"), "w").write("root:x:0:0:root:/root:/bin/sh\n")
        open(os.path.join(root, "etc", "group"), "w").write("root:x:0:\n")
        # Every arm64 executable of the build, at its path.
        executables = []
        for dirpath, _, names in os.walk(build):
            for n in names:
                p = os.path.join(dirpath, n)
                if os.path.isfile(p) and os.access(p, os.X_OK) and elf_machine(p) == "aarch64":
                    executables.append(p)
        for p in executables:
            dst = root + p
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            shutil.copy2(p, dst)
        for name, (d, path) in library_closure(executables, sysroot).items():
            os.makedirs(os.path.join(root, d), exist_ok=True)
            shutil.copy2(os.path.realpath(path), os.path.join(root, d, name))
        loader = "lib/ld-linux-aarch64.so.1"
        os.makedirs(os.path.join(root, "lib"), exist_ok=True)
        shutil.copy2(os.path.realpath(os.path.join(sysroot, loader)), os.path.join(root, loader))
        tracked = subprocess.check_output(["git", "ls-files", "-z"], cwd=source).split(b"\0")
        for f in tracked:
            if f:
                src = os.path.join(source, f.decode())
                if os.path.isfile(src) and not os.path.islink(src):
                    dst = root + src
                    os.makedirs(os.path.dirname(dst), exist_ok=True)
                    shutil.copy2(src, dst)
        for entry in selected.values():
            os.makedirs(root + entry["cwd"], exist_ok=True)
        init = os.path.join(root, "init")
        forkliftd = os.path.join(build, "src", "forkliftd")
        open(init, "w").write(init_script(selected, source, args.run_for,
                                          forkliftd if forkliftd in executables else None))
        os.chmod(init, os.stat(init).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        initrd = os.path.join(work, "initrd.cpio.gz")
        make_cpio(root, initrd)
        print(f"initramfs: {os.path.getsize(initrd) / 1e6:.0f} MB compressed")
        if not args.keep:
            shutil.rmtree(root)

        serial_path = os.path.join(work, "serial.log")
        started = time.time()
        cmd = ["qemu-system-aarch64", "-M", "virt", "-cpu", args.cpu, "-smp", "2", "-m", "4096",
               "-display", "none", "-no-reboot", "-nic", "none", "-monitor", "none",
               "-serial", f"file:{serial_path}",
               "-kernel", os.path.join(sysroot, "boot", kernels[-1]), "-initrd", initrd,
               "-append", "console=ttyAMA0 rdinit=/init quiet panic=-1"]
        try:
            subprocess.run(cmd, timeout=args.timeout, check=False)
        except subprocess.TimeoutExpired:
            print(f"arm64 guest: no power-off within {args.timeout} s")
        elapsed = time.time() - started
        serial = open(serial_path, errors="replace").read().replace("\r", "")
        for line in serial.splitlines():
            if line.startswith(("ARM64 ", "ARM64RUN")):
                print(line)
        m = re.search(r"ARM64STATS-BEGIN\n(.*?)\nARM64STATS-END", serial, re.S)
        if m and args.stats_json:
            open(args.stats_json, "w").write(m.group(1).strip() + "\n")
            print(f"loop statistics in the guest: {args.stats_json}")
        return report(serial, selected, total, f"arm64 guest, {elapsed:.0f} s")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
