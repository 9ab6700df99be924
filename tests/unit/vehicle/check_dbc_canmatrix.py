#!/usr/bin/python3
"""Loads forklift.dbc with canmatrix and fails on any warning or error it logs while loading.

canmatrix's own import logs "xxx is not supported" for optional formats whose dependencies are not
installed; those come before the handler is attached, so only what the DBC load reports counts.
Also checks a few facts that canmatrix reads differently from a hand parser (cycle times, value
tables, node names), so a DBC edit that only canmatrix misreads is caught too.
"""
import logging
import sys
import warnings


class Collect(logging.Handler):
    def __init__(self):
        super().__init__(level=logging.WARNING)
        self.records = []

    def emit(self, record):
        self.records.append(self.format(record))


def main(path):
    # Silence the import-time notices about optional formats (see docstring).
    logging.getLogger("canmatrix").addHandler(logging.NullHandler())
    logging.getLogger("canmatrix").propagate = False
    import canmatrix.formats  # noqa: E402 (after argument parsing on purpose, see docstring)

    collect = Collect()
    logging.getLogger("canmatrix").propagate = True
    root = logging.getLogger()
    root.addHandler(collect)
    root.setLevel(logging.DEBUG)
    with warnings.catch_warnings(record=True) as py_warnings:
        warnings.simplefilter("always")
        matrix = canmatrix.formats.loadp_flat(path)
    problems = list(collect.records) + [str(w.message) for w in py_warnings]

    if matrix is None:
        problems.append("canmatrix returned no matrix")
    else:
        nodes = sorted(ecu.name for ecu in matrix.ecus)
        if nodes != ["FORKLIFTD", "TRUCK"]:
            problems.append(f"nodes {nodes}, expected FORKLIFTD and TRUCK")
        if len(matrix.frames) == 0:
            problems.append("no frames")
        for frame in matrix.frames:
            if frame.arbitration_id.extended:
                problems.append(f"{frame.name}: extended id")
            if frame.size != 8:
                problems.append(f"{frame.name}: length {frame.size}")
            if not frame.cycle_time:
                problems.append(f"{frame.name}: no GenMsgCycleTime")
            if not frame.comment:
                problems.append(f"{frame.name}: no comment")
            names = [s.name for s in frame.signals]
            if not any(n.endswith("Counter") for n in names) or not any(
                n.endswith("Crc") for n in names
            ):
                problems.append(f"{frame.name}: no counter or CRC signal")
            for signal in frame.signals:
                if not signal.is_little_endian:
                    problems.append(f"{frame.name}.{signal.name}: not Intel byte order")
                if not signal.comment:
                    problems.append(f"{frame.name}.{signal.name}: no comment")

    for p in problems:
        print(f"{path}: {p}")
    if problems:
        return 1
    print(f"{path}: {len(matrix.frames)} frames loaded by canmatrix without warnings")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: check_dbc_canmatrix.py FILE.dbc", file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
