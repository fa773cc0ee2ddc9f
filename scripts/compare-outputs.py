#!/usr/bin/python3
"""Compares two doggy output folders: every CSV and JSON file present in the first must be in the
second with the same content, apart from wall-clock measurements (solve and wall times, dates,
rates, the real-time factor, the version stamp) and the folders of absolute paths (two runs from
two checkouts or into two output folders: only the file names are compared). For refactors that
must not change a number.

Usage: scripts/compare-outputs.py BEFORE_DIR AFTER_DIR
Exit 0 when equal, 1 with one line per difference, 2 for a bad argument.
"""
import csv
import json
import math
import os
import re
import sys

# Keys and columns that are measurements of the clock, not results.
WALL_CLOCK = re.compile(r"(solve_time|wall_time|_time_s$|elapsed|evaluations_per_s|time_ratio|finished_utc|"
                        r"realtime_factor|doggy_version|^version$|started|duration)")


def numbers_equal(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, str) and isinstance(b, str) and a.startswith("/") and b.startswith("/"):
        return os.path.basename(a) == os.path.basename(b)
    return a == b


def compare_json(path, a, b, where, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if WALL_CLOCK.search(key):
                continue
            if key not in a or key not in b:
                out.append(f"{path}: {where}{key}: only in {'after' if key not in a else 'before'}")
                continue
            compare_json(path, a[key], b[key], f"{where}{key}.", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: {where[:-1]}: {len(a)} items before, {len(b)} after")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare_json(path, x, y, f"{where}[{i}].", out)
    elif not numbers_equal(a, b):
        out.append(f"{path}: {where[:-1]}: {a!r} before, {b!r} after")


def compare_csv(path, before, after, out):
    def rows(file):
        with open(file, newline="") as f:
            return [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    a, b = rows(before), rows(after)
    if not a or not b or a[0] != b[0] or len(a) != len(b):
        out.append(f"{path}: header or row count differs")
        return
    keep = [i for i, name in enumerate(a[0]) if not WALL_CLOCK.search(name)]
    for n, (x, y) in enumerate(zip(a[1:], b[1:]), start=2):
        for i in keep:
            if i < len(x) and i < len(y) and x[i] != y[i]:
                out.append(f"{path}: line {n} column {a[0][i]}: {x[i]} before, {y[i]} after")


def main():
    if len(sys.argv) != 3 or not all(os.path.isdir(d) for d in sys.argv[1:]):
        print("usage: compare-outputs.py BEFORE_DIR AFTER_DIR (two folders)", file=sys.stderr)
        return 2
    before, after = sys.argv[1:]
    out, compared = [], 0
    for root, _, files in os.walk(before):
        for name in sorted(files):
            if not name.endswith((".csv", ".json")):
                continue
            rel = os.path.relpath(os.path.join(root, name), before)
            other = os.path.join(after, rel)
            if not os.path.exists(other):
                out.append(f"{rel}: missing after")
                continue
            compared += 1
            if name.endswith(".json"):
                with open(os.path.join(before, rel)) as f, open(other) as g:
                    compare_json(rel, json.load(f), json.load(g), "", out)
            else:
                compare_csv(rel, os.path.join(before, rel), other, out)
    for line in out:
        print(line)
    print(f"compare-outputs: {compared} files compared, {len(out)} differences", file=sys.stderr)
    return 0 if not out else 1


if __name__ == "__main__":
    sys.exit(main())
