#!/usr/bin/env python3
"""mu(I) of Eq. 1 refitted on subsets of the tip-layer points of committed results.

A diagnostic for the comparison of our mu(I) with the paper's (docs/results.md, "Fitted from
the seven speeds", "Why our mu(I) differs from the paper's"; written 2026-12-15, 00d5f70):
`fit` fits Eq. 1
to every valid tip-layer bin above analysis.zmin, at every speed. The paper quotes
"the inertial number at the first layer adjacent to the inner boundary varies in a range
of [0.003, 0.25]", so its fit saw no point above I = 0.25, while ours reach I ~ 1 near the
free surface, where P -> 0. This script refits the same points (same validity, same
standard errors, weighted least squares with scipy) restricted by I or by depth below the
free surface, so that the effect of the range of I on mu_s, mu_g - mu_s and I0 is measured,
not guessed.

usage: scripts/mu_i_subsets.py --results data/results/paper-wedge [--strain-min S] [--zmin Z]
       [--tsv OUT]

The speeds are those of --results/V*/ (one folder, one set, as in `make figures RESULTS=`).
"""
import argparse
import glob
import os
import sys

import h5py
import numpy as np
from scipy.optimize import curve_fit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from results import write_text_atomic  # noqa: E402


def eq1(I, mus, dmu, I0):
    return mus + dmu / (I0 / I + 1.0)


def tip_points(path, zmin_d, strain_min=None):
    """The tip-layer points (V, I, mu, se_mu, depth / d) of one fields file, as `fit` takes
    them (stored validity, z >= zmin), and, if strain_min is given, those with the rheology
    group's validity rebuilt for that strain threshold instead (else an empty list).
    zmin_d None: the file's own zmin (the one `average` and `fit` used)."""
    with h5py.File(path, "r") as f:
        d = float(f.attrs["d_mean"])
        Ri = float(f.attrs["Ri"])
        bed = float(f.attrs["bed_height"])
        zmin = zmin_d * d if zmin_d is not None else float(f.attrs["zmin"])
        r = f["grid/r"][:]
        z = f["grid/z"][:]
        i = int(np.argmax(r > Ri))
        ok = f["valid/rheology"][i, :].astype(bool)
        I = f["fields/I"][i, :]
        mu = f["fields/mu"][i, :]
        se = f["stderr/mu"][i, :]
        V = float(f.attrs["speed"])
        relaxed_ok = None
        if strain_min is not None:
            # the rheology group's validity with another strain threshold: stress and
            # density valid, enough samples, a strain rate and its error defined
            # (average/field_sets.hpp), strain above the threshold; checked to give the
            # stored mask back at the scene's own threshold
            base = (f["valid/stress"][i, :].astype(bool) & f["valid/density"][i, :].astype(bool)
                    & (f["samples/n_particles"][i, :] >= float(f.attrs["min_samples"]))
                    & np.isfinite(f["fields/gamma_dot"][i, :])
                    & np.isfinite(f["stderr/gamma_dot"][i, :]))
            strain = f["fields/strain"][i, :]
            own = float(f.attrs["strain_min"]) if "strain_min" in f.attrs else 10.0
            with np.errstate(invalid="ignore"):
                again = base & (strain > own) & np.isfinite(mu) & np.isfinite(I)
                if not np.array_equal(again, ok):
                    sys.exit(f"mu_i_subsets.py: error: {path}: cannot rebuild valid/rheology")
                relaxed_ok = base & (strain > strain_min) & np.isfinite(mu) & np.isfinite(I)

    def points(mask):
        keep = mask & (z >= zmin) & np.isfinite(I) & np.isfinite(mu) & (se > 0)
        depth = (bed - z[keep]) / d
        return [(V, a, b, c, e) for a, b, c, e in zip(I[keep], mu[keep], se[keep], depth)]

    return points(ok), (points(relaxed_ok) if relaxed_ok is not None else [])


def fit(points):
    if len(points) < 4:
        return None
    I = np.array([p[1] for p in points])
    mu = np.array([p[2] for p in points])
    se = np.array([p[3] for p in points])
    try:
        p, cov = curve_fit(eq1, I, mu, p0=(0.35, 0.3, 0.3), sigma=se, absolute_sigma=True,
                           bounds=([0, 0, 1e-4], [2, 2, 100]), maxfev=20000)
    except (RuntimeError, ValueError):
        return None
    chi2 = float(np.sum(((mu - eq1(I, *p)) / se) ** 2)) / max(1, len(I) - 3)
    # a parameter on a bound of the search box is not determined by these points
    at_bound = bool(p[1] >= 2 * (1 - 1e-6) or p[2] >= 100 * (1 - 1e-6) or p[2] <= 1e-4 * 1.01)
    # standard errors from the given errors alone, not scaled by the reduced chi2: the
    # convention of `fit` (common/nls.cpp), so that the first row reproduces closures.tsv;
    # multiply by sqrt(chi2_red) where it exceeds 1 for the scatter-based error
    s = np.sqrt(np.diag(cov))
    return p, s, chi2, len(I), I.min(), I.max(), at_bound


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True)
    ap.add_argument("--zmin", type=float,
                    help="lowest height / d (default: each file's own analysis.zmin)")
    ap.add_argument("--tsv", help="also write the table here")
    ap.add_argument("--strain-min", type=float,
                    help="also refit with this strain threshold instead of the stored validity")
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.results, "V*", "fields.h5")))
    if not files:
        sys.exit("mu_i_subsets.py: error: no V*/fields.h5 under " + a.results)
    pts, relaxed = [], []
    for f in files:
        strict, rel = tip_points(f, a.zmin, a.strain_min)
        pts += strict
        relaxed += rel
    subsets = [
        ("all tip-layer points (as fit)", pts, lambda p: True),
        ("I <= 0.25 (the paper's range)", pts, lambda p: p[1] <= 0.25),
        ("I <= 0.5", pts, lambda p: p[1] <= 0.5),
        ("depth >= 10 d", pts, lambda p: p[4] >= 10),
        ("depth >= 15 d", pts, lambda p: p[4] >= 15),
    ]
    if relaxed:
        tag = f"strain > {a.strain_min:g}"
        subsets += [(f"{tag}: all tip-layer points", relaxed, lambda p: True),
                    (f"{tag}: depth >= 10 d", relaxed, lambda p: p[4] >= 10)]
    rows = ["subset\tn\tI_min\tI_max\tmu_s\tse\tdmu\tse\tI0\tse\tchi2_red\tnote"]
    for name, points, keep in subsets:
        r = fit([p for p in points if keep(p)])
        if r is None:
            rows.append(f"{name}\t-\t\t\t(no fit)")
            continue
        p, s, chi2, n, lo, hi, at_bound = r
        note = "saturation not determined (dmu, I0 on a bound)" if at_bound else ""
        rows.append(f"{name}\t{n}\t{lo:.3f}\t{hi:.3f}\t{p[0]:.3f}\t{s[0]:.3f}\t{p[1]:.3f}\t"
                    f"{s[1]:.3f}\t{p[2]:.3f}\t{s[2]:.3f}\t{chi2:.2f}\t{note}")
    speeds = sorted({p[0] for p in pts})
    out = "\n".join(rows) + "\n"
    zmin = f"zmin {a.zmin} d" if a.zmin is not None else "zmin of each file"
    sys.stdout.write(f"# {len(files)} speeds {speeds}, {zmin}; paper: mu_s 0.366, "
                     "dmu 0.4438, I0 0.55\n" + out)
    if a.tsv:
        write_text_atomic(a.tsv, out)


if __name__ == "__main__":
    main()
