#!/usr/bin/env python3
"""Mutation testing of src/safety: every mutant of supervisor.cpp must be killed by unit_safety.

Mutations, one at a time, on code lines (not comments): comparison operators flipped or loosened
(< <=, > >=, == !=), && <-> ||, true <-> false, numeric constants changed (x -> 0 or x -> 2x),
whole statements dropped, and if-conditions negated. Each mutant is compiled with the build's
recorded command in a folder of its own and linked ahead of the library holding the original, and
the safety tests run, --jobs mutants at a time; a mutant that compiles and passes every test
SURVIVED. Mutants listed in
tools/mutation_equivalent.txt (with the reason they cannot change behaviour) are accepted.

Works on a private copy of the tracked tree (never on the shared working tree), so other builds
are not disturbed. Exit status 1 if any non-equivalent mutant survives.

  tools/mutate_safety.py [--jobs N] [--limit K] [--report docs/safety-mutation.txt]
                        [--lines 55,102] [--only-from docs/safety-mutation.txt] [--work DIR]

By default every mutant is run. To iterate on a few survivors:
  --lines L1,L2,...   only the mutants on those (1-based) lines of supervisor.cpp;
  --only-from REPORT  only the mutants a previous report lists as SURVIVED (same KEYs, so the
                      lines of supervisor.cpp must not have moved since);
  --work DIR          build in DIR and keep it (re-runs rebuild only what changed) instead of a
                      fresh temporary copy that is deleted at the end.
Both filters together select the mutants that pass both. A subset run says so in its summary.
"""
import argparse
import concurrent.futures
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

TARGET = "src/safety/supervisor.cpp"

COMPARISONS = [("<=", "<"), (">=", ">"), ("==", "!="), ("!=", "=="), ("<", "<="), (">", ">=")]


def code_part(line):
    """The line without a trailing // comment (string literals in this file hold no //)."""
    i = line.find("//")
    return line if i < 0 else line[:i]


def mutants(lines):
    """Yields (line_index, description, new_line)."""
    for i, line in enumerate(lines):
        code = code_part(line)
        comment = line[len(code):]
        stripped = code.strip()
        if not stripped or stripped.startswith("#") or stripped.startswith("case ") \
                or "return \"" in stripped:
            continue
        # Comparisons: one occurrence at a time. Skip template brackets and the -> operator.
        for op, repl in COMPARISONS:
            for m in re.finditer(re.escape(op), code):
                s, e = m.start(), m.end()
                before = code[s - 1] if s > 0 else " "
                after = code[e] if e < len(code) else " "
                if op in ("<", ">") and (before in "<>-=!" or after in "<>="):
                    continue
                if op in ("<", ">") and re.search(r"(clamp|static_cast|array|numeric_limits)\s*$",
                                                  code[:s]):
                    continue
                if op == ">" and before == "-":
                    continue
                yield i, f"{op} -> {repl} at col {s + 1}", code[:s] + repl + code[e:] + comment
        for op, repl in (("&&", "||"), ("||", "&&")):
            for m in re.finditer(re.escape(op), code):
                yield i, f"{op} -> {repl} at col {m.start() + 1}", \
                    code[:m.start()] + repl + code[m.end():] + comment
        for word, repl in (("true", "false"), ("false", "true")):
            for m in re.finditer(r"\b%s\b" % word, code):
                yield i, f"{word} -> {repl} at col {m.start() + 1}", \
                    code[:m.start()] + repl + code[m.end():] + comment
        for m in re.finditer(r"(?<![\w.])(\d+\.\d+|\d+)(?![\w.])", code):
            value = m.group(1)
            if re.search(r"k\w*Id\b|\[\s*$", code[:m.start()]):
                continue
            number = float(value)
            if number == 0:
                replacements = {"1.0" if "." in value else "1"}
            else:
                replacements = {"0.0" if "." in value else "0",
                                repr(number * 2) if "." in value else str(int(number) * 2 + 1)}
            for repl in sorted(replacements):
                yield i, f"constant {value} -> {repl} at col {m.start() + 1}", \
                    code[:m.start()] + repl + code[m.end():] + comment
        if re.match(r"\s*if \(.*\) \{\s*$", code) or re.match(r"\s*if \(.*\)\s*\w.*;\s*$", code):
            m = re.match(r"(\s*if \()(.*)(\)( \{|\s*\w.*;)\s*)$", code)
            if m:
                yield i, "if condition negated", m.group(1) + "!(" + m.group(2) + ")" + m.group(3) \
                    + comment
        if stripped.endswith(";") and not stripped.startswith(("return", "const ", "static ",
                                                               "using ", "}")) \
                and "=" in stripped or re.match(r"\s*\+\+|\s*\w+\(.*\);\s*$", code):
            if stripped.endswith(";") and not stripped.startswith(("return", "const ")):
                yield i, "statement dropped", re.sub(r"\S.*", ";", code, count=1) + comment


def load_equivalents(path):
    entries = {}
    if os.path.exists(path):
        for raw in open(path):
            raw = raw.rstrip("\n")
            if not raw.strip() or raw.startswith("#"):
                continue
            key, _, reason = raw.partition(" | ")
            entries[key.strip()] = reason.strip()
    return entries


def load_survivors(path):
    """The KEYs a previous report lists as SURVIVED."""
    keys = set()
    for raw in open(path):
        if raw.startswith("SURVIVED "):
            keys.add(raw[len("SURVIVED "):].rstrip("\n").strip())
    return keys


def parse_lines(text):
    lines = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            lo, hi = part.split("-", 1)
            lines.update(range(int(lo), int(hi) + 1))
        else:
            lines.add(int(part))
    return lines


def mutant_commands(build, source, test):
    """The build's own compile command for SOURCE and link command for TEST, as argument lists."""
    compile_cmd = None
    for entry in json.load(open(os.path.join(build, "compile_commands.json"))):
        if os.path.realpath(entry["file"]) == os.path.realpath(source):
            compile_cmd = entry.get("arguments") or shlex.split(entry["command"])
    if compile_cmd is None:
        raise SystemExit(f"no compile command for {source} in {build}")
    target = os.path.relpath(test, build)
    recorded = subprocess.check_output(["ninja", "-C", build, "-t", "commands", target],
                                       text=True).strip().split("\n")[-1]
    # CMake's link rule is ": && LINK && post-build steps"; the link is the second part.
    link = [part for part in recorded.split(" && ") if part.strip() not in ("", ":")][0]
    link_cmd = shlex.split(link)
    if target not in link_cmd:
        raise SystemExit(f"unexpected link command for {target}: {link}")
    return compile_cmd, link_cmd


def try_mutant(build, source, n, text, compile_cmd, link_cmd):
    """'stillborn', 'killed' or 'passed' for one mutant, built and run in a folder of its own."""
    folder = os.path.join(build, "mutants", str(n))
    os.makedirs(folder, exist_ok=True)
    # The file includes only through the build's -I paths, so it compiles from any folder.
    mutant_source = os.path.join(folder, os.path.basename(source))
    obj = os.path.join(folder, "mutant.o")
    exe = os.path.join(folder, "unit_safety")
    try:
        open(mutant_source, "w").write(text)
        cmd = list(compile_cmd)
        cmd[cmd.index("-o") + 1] = obj
        cmd[cmd.index("-c") + 1] = mutant_source
        if subprocess.call(cmd, cwd=build, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL) != 0:
            return "stillborn"
        link = list(link_cmd)
        at = link.index("-o")
        link[at + 1] = exe
        link[at + 2:at + 2] = [obj]
        if subprocess.call(link, cwd=build, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL) != 0:
            return "stillborn"
        try:
            passed = subprocess.call([exe, "--gtest_brief=1"], cwd=folder,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     timeout=60) == 0
        except subprocess.TimeoutExpired:
            passed = False  # a hang is detected by the test run: killed
        return "passed" if passed else "killed"
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--limit", type=int, default=0, help="stop after this many mutants (0 = all)")
    ap.add_argument("--report", default="")
    ap.add_argument("--lines", default="",
                    help="only mutants on these lines of supervisor.cpp, e.g. 55,102 or 100-110")
    ap.add_argument("--only-from", default="",
                    help="only the mutants a previous report lists as SURVIVED")
    ap.add_argument("--work", default="",
                    help="persistent work directory (kept; incremental rebuilds)")
    args = ap.parse_args()
    root = subprocess.check_output(["git", "rev-parse", "--show-toplevel"], text=True).strip()
    equivalents = load_equivalents(os.path.join(root, "tools", "mutation_equivalent.txt"))
    only_lines = parse_lines(args.lines) if args.lines else None
    only_keys = load_survivors(args.only_from) if args.only_from else None
    subset = only_lines is not None or only_keys is not None or args.limit > 0

    work = os.path.abspath(args.work) if args.work else tempfile.mkdtemp(
        prefix="forklift-mutation-")
    os.makedirs(work, exist_ok=True)
    try:
        files = subprocess.check_output(["git", "ls-files", "-z"], cwd=root).split(b"\0")
        for f in files:
            if not f:
                continue
            src = os.path.join(root, f.decode())
            dst = os.path.join(work, f.decode())
            if os.path.isfile(src):
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                if os.path.exists(dst) and open(src, "rb").read() == open(dst, "rb").read():
                    continue  # unchanged: keep its time stamp, so a kept build stays valid
                shutil.copy2(src, dst)
                os.utime(dst)  # newer than any object built from an older copy
        build = os.path.join(work, "build")
        subprocess.check_call(["cmake", "-S", work, "-B", build, "-G", "Ninja",
                               "-DCMAKE_BUILD_TYPE=Debug", "-DFORKLIFT_BUILD_BENCH=OFF"],
                              stdout=subprocess.DEVNULL)
        subprocess.check_call(["ninja", "-C", build, f"-j{args.jobs}", "unit_safety"],
                              stdout=subprocess.DEVNULL)
        test = os.path.join(build, "tests", "unit", "safety", "unit_safety")
        if subprocess.call([test, "--gtest_brief=1"], stdout=subprocess.DEVNULL) != 0:
            print("the unmutated tests fail: fix them first")
            return 2

        path = os.path.join(work, TARGET)
        original = open(path).read()
        lines = original.split("\n")
        compile_cmd, link_cmd = mutant_commands(build, path, test)
        # The machinery itself: the unmutated file built this way must pass.
        if try_mutant(build, path, -1, original, compile_cmd, link_cmd) != "passed":
            print("the unmutated file, compiled and linked as the mutants are, fails: "
                  "the build's commands could not be reused")
            return 2
        results = {"killed": 0, "survived": 0, "equivalent": 0, "stillborn": 0}
        survivors = []
        accepted = []  # equivalent mutants that survived, with their reasons
        listed_but_killed = []
        stillborn = []
        started = time.time()
        seen_keys = set()
        selected = []
        for i, what, new_line in mutants(lines):
            key = f"{TARGET}:{i + 1}: {what}"
            seen_keys.add(key)
            if only_lines is not None and i + 1 not in only_lines:
                continue
            if only_keys is not None and key not in only_keys:
                continue
            if args.limit and len(selected) >= args.limit:
                continue
            selected.append((len(selected), key, lines[:i] + [new_line] + lines[i + 1:], new_line))

        def run(item):
            n, key, mutated, _ = item
            return n, try_mutant(build, path, n, "\n".join(mutated), compile_cmd, link_cmd)

        # Mutants run side by side, each compiled from its own copy of the file with the build's
        # recorded command and linked ahead of the library that holds the original object, so
        # the linker takes the mutant's definitions (the shared build is never touched).
        outcomes = {}
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            for n, outcome in pool.map(run, selected):
                outcomes[n] = outcome
                key = selected[n][1]
                if outcome == "stillborn":
                    print(f"{key}: did not compile", flush=True)
                else:
                    passed = outcome == "passed"
                    print(f"{key}: {'survived' if passed and key not in equivalents else 'ok'}",
                          flush=True)
        for n, key, _, new_line in selected:
            outcome = outcomes[n]
            if outcome == "stillborn":
                results["stillborn"] += 1
                stillborn.append(key)
            elif outcome == "killed":
                results["killed"] += 1
                if key in equivalents:
                    listed_but_killed.append(key)
            elif key in equivalents:
                results["equivalent"] += 1
                accepted.append(f"{key} | {equivalents[key]}")
            else:
                results["survived"] += 1
                survivors.append(f"{key}\n    {new_line.strip()}")
        open(path, "w").write(original)
        elapsed = time.time() - started
        summary = (f"mutants: {sum(results.values())}  killed {results['killed']}  "
                   f"equivalent {results['equivalent']}  survived {results['survived']}  "
                   f"did not compile {results['stillborn']}  ({elapsed:.0f} s)")
        if subset:
            summary += f"  [subset of {len(seen_keys)} mutants]"
        print(summary)
        for s in survivors:
            print("SURVIVED " + s)
        # Entries of the equivalents file that name no mutant of the current file (lines moved).
        stale_entries = sorted(k for k in equivalents if k not in seen_keys)
        for k in stale_entries:
            print("WARNING: tools/mutation_equivalent.txt lists a mutant that does not exist: " + k)
        for k in listed_but_killed:
            print("WARNING: listed as equivalent but killed by the tests (remove it): " + k)
        if args.report:
            commit = subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], cwd=root,
                                             text=True).strip()
            changed = subprocess.check_output(
                ["git", "status", "--porcelain", "--", "src/safety", "tests/unit/safety",
                 "tools/mutation_equivalent.txt"], cwd=root, text=True).strip()
            with open(os.path.join(root, args.report), "w") as out:
                out.write("# tools/mutate_safety.py " + " ".join(sys.argv[1:]) + "\n")
                out.write(f"# {time.strftime('%Y-%m-%d %H:%M', time.localtime(started))} - "
                          f"{time.strftime('%H:%M %Z')}, src/safety and tests/unit/safety of "
                          f"commit {commit}"
                          + (" with uncommitted changes" if changed else "") + "\n")
                out.write(summary + "\n")
                for s in survivors:
                    out.write("SURVIVED " + s + "\n")
                for a in accepted:
                    out.write("EQUIVALENT " + a + "\n")
                for k in stillborn:
                    out.write("DID NOT COMPILE " + k + "\n")
        return 1 if survivors or stale_entries else 0
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
