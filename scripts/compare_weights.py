#!/usr/bin/env python3
"""Max and mean absolute difference of two ASCII .dmat weight files (no dependencies).

Usage: python3 scripts/compare_weights.py A.dmat B.dmat
"""
import sys


def read_dmat(path):
    with open(path) as f:
        cols, rows = map(int, f.readline().split())
        vals = [float(x) for x in f.read().split()]
    if len(vals) != cols * rows:
        sys.exit(f"{path}: expected {cols * rows} values, found {len(vals)}")
    return rows, cols, vals  # column-major


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    ra, ca, a = read_dmat(sys.argv[1])
    rb, cb, b = read_dmat(sys.argv[2])
    if (ra, ca) != (rb, cb):
        sys.exit(f"sizes differ: {ra}x{ca} vs {rb}x{cb}")
    diffs = [abs(x - y) for x, y in zip(a, b)]
    print(f"{ra} x {ca}: max |difference| {max(diffs):.4g}, mean {sum(diffs) / len(diffs):.4g}")


if __name__ == "__main__":
    main()
