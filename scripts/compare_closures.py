#!/usr/bin/python3
"""Row-by-row comparison of two sets of fitted laws (closures.tsv of `bin/fit`).

  compare_closures.py --a A/closures.tsv --b B/closures.tsv [--rows PREFIX ...]

For every parameter fitted in both files with a standard error (per-speed rows such as
stress A_over_Ri2[V=...] and the global laws: mu_I, T scaling, viscosity, mu_KT, L~), prints
one TSV row: fit, parameter, a, se_a, b, se_b, z = (a - b) / sqrt(se_a^2 + se_b^2), and then
a summary per fit: rows compared, rms z, the largest |z|. Two fits of the same physics whose
errors are honest give rms z near 1. --rows keeps only the rows whose "fit<TAB>parameter"
starts with one of the prefixes (e.g. "mu_I" "viscosity").

A failure (a missing or unreadable file, no common row) is one line
`compare_closures: error: ...` and exit status 1.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from paper_choices import read_closures  # noqa: E402


def fail(msg):
    print("compare_closures: error: " + msg, file=sys.stderr)
    sys.exit(1)


def read(path):
    """{(fit, parameter): (value, stderr)} of the rows with a finite value and error > 0."""
    try:
        rows = read_closures(path)
    except OSError as e:
        fail(path + ": " + (e.strerror or "cannot be read"))
    except ValueError:
        fail(path + ": not a closures table")
    return {k: (v, e) for k, (v, e) in rows.items()
            if math.isfinite(v) and math.isfinite(e) and e > 0}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", required=True)
    ap.add_argument("--b", required=True)
    ap.add_argument("--rows", nargs="*", default=[])
    a = ap.parse_args()
    ra, rb = read(a.a), read(a.b)
    keys = [k for k in ra if k in rb and
            (not a.rows or any((k[0] + "\t" + k[1]).startswith(p) for p in a.rows))]
    if not keys:
        fail("no fitted parameter with an error in both " + a.a + " and " + a.b)
    print("fit\tparameter\ta\tse_a\tb\tse_b\tz")
    per_fit = {}
    for k in keys:
        (x, ex), (y, ey) = ra[k], rb[k]
        z = (x - y) / math.hypot(ex, ey)
        per_fit.setdefault(k[0], []).append(z)
        print("%s\t%s\t%.6g\t%.3g\t%.6g\t%.3g\t%+.2f" % (k[0], k[1], x, ex, y, ey, z))
    print("# fit\trows\trms_z\tmax_abs_z")
    for fit, zs in per_fit.items():
        print("# %s\t%d\t%.2f\t%.2f" % (fit, len(zs), math.sqrt(sum(z * z for z in zs) / len(zs)),
                                        max(abs(z) for z in zs)))


if __name__ == "__main__":
    main()
