#!/usr/bin/env python3
"""Checks that two output folders of a study hold the same results bit for bit.

Usage: scripts/same-outputs.py DIR_A DIR_B

Every CSV, SVG and PNG file of either folder must be in both, byte for byte; summary.json,
sweep.json and comparison.json must be equal as JSON trees (numbers exactly) apart from what
depends on the machine's speed: the top-level `timing` object, and `holds`, `verdict` and
`evidence` of a claim about computation. report.md quotes the timings and is not compared. Exit code 0 when
equal, 1 with each difference printed.
"""
import json
import pathlib
import sys


def strip(tree):
    """The tree without what depends on the machine's speed."""
    tree.pop("timing", None)
    for claim in tree.get("claims", []):
        if "computation" in claim.get("statement", ""):
            claim.pop("holds", None)
            claim.pop("verdict", None)
            claim.pop("evidence", None)
    return tree


def main(a, b):
    a, b = pathlib.Path(a), pathlib.Path(b)
    problems = []
    names = sorted({p.name for d in (a, b) for p in d.iterdir() if p.is_file()})
    compared = 0
    for name in names:
        pa, pb = a / name, b / name
        suffix = pa.suffix
        if suffix not in (".csv", ".svg", ".png", ".json"):
            continue
        if not pa.is_file() or not pb.is_file():
            problems.append(f"{name}: only in {a if pa.is_file() else b}")
            continue
        compared += 1
        if suffix == ".json":
            ta, tb = (strip(json.loads(p.read_text())) for p in (pa, pb))
            if ta != tb:
                problems.append(f"{name}: the JSON trees differ (timings aside)")
        elif pa.read_bytes() != pb.read_bytes():
            problems.append(f"{name}: the files differ")
    for p in problems:
        print(p)
    if compared == 0:
        print(f"nothing to compare in {a} and {b}")
        return 1
    if not problems:
        print(f"{compared} files the same in {a} and {b} (timings aside)")
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
