#!/usr/bin/python3
"""Run-to-run scatter of the fitted laws from replicas: two runs of one speed from two packs.

  replica_scatter.py --pair A.h5 B.h5 [--pair ...] [--fit bin/fit] [--out scatter.tsv]

Every error `fit` gives comes from the bins' block errors of one run. A replica (the same
speed and protocol from another pack realisation) shows how far a second run of the same
physics lands. For each pair this script fits each file alone with `fit --skip-failed` and
compares, row by row, the per-speed laws (tau = A/r^2 per depth, the slip and the band
width of the velocity fit, L~ of Eq. 45): z = (a - b) / sqrt(se_a^2 + se_b^2). It compares, bin
by bin (scripts/compare_runs.py), the fields the global laws are made of: mu in the tip layer
(mu(I), Eq. 1), T and phi where phi > 0.59 (T scaling, viscosity, mu_KT), phi in the band.

Printed (TSV, and --out): for each family the number of compared rows or bins, the rms z
and k = max(1, rms z): the factor by which the fit error of that law understates its
run-to-run scatter. A law's scatter-based error is k times its fit error (one rms z from
1-2 pairs is itself uncertain by about 1/sqrt(2 N) relative for N compared values).

A failure is one line `replica_scatter: error: ...` and exit status 1.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_runs as cr  # noqa: E402
from paper_choices import read_closures  # noqa: E402
from results import write_text_atomic  # noqa: E402

# per-speed rows of closures.tsv compared between the two runs of a pair: family -> prefix
PER_SPEED = [("stress A/Ri^2", "stress\tA_over_Ri2["), ("slip", "velocity\tslip["),
             ("band width", "velocity\tband_width_d["), ("L~", "temperature\tL_tilde[V="),
             ("D_T", "diffusion\tDT\t")]


def fail(msg):
    print("replica_scatter: error: " + msg, file=sys.stderr)
    sys.exit(1)


def fit_alone(fit, fields, tmp):
    out = os.path.join(tmp, "c%d" % abs(hash(fields)))
    r = subprocess.run([fit, "--skip-failed", "--fields", fields, "--out", out + ".h5",
                        "--tsv", out + ".tsv"], capture_output=True, text=True)
    if r.returncode != 0:
        fail(fields + ": fit failed: " + (r.stderr.strip().splitlines() or ["?"])[-1])
    # the rows with an error, keyed "fit\tparameter" as PER_SPEED's prefixes
    return {f + "\t" + p: vs for (f, p), vs in read_closures(out + ".tsv").items()
            if np.isfinite(vs[1])}


def law_z(a, b):
    z = {}
    for fam, prefix in PER_SPEED:
        for key, (va, sa) in a.items():
            if (key + "\t").startswith(prefix) and key in b:
                vb, sb = b[key]
                if sa > 0 and sb > 0:
                    z.setdefault(fam, []).append((va - vb) / np.hypot(sa, sb))
    return z


def bin_z(A, B, name, select):
    """z of one observable of the loaded runs A, B over the bins chosen by select(A, ia) (a
    mask on A's grid)."""
    ia, ib = cr.common(A, B)
    scale = dict((n, s) for n, _, s in cr.OBSERVABLES)[name]
    dv, sa, sb, ok = cr.differences(A, B, name, scale, ia, ib, select(A, ia))
    return list((dv[ok] / np.sqrt(sa[ok] ** 2 + sb[ok] ** 2)).ravel())


def tip_layer(run, ia):
    x = run["r"] - run["Ri"] / run["d"]
    first = np.argmax(x > 0)  # the first bin beyond the tip (fit's mu(I) points)
    m = np.zeros((run["r"].size, ia.size), bool)
    m[first, :] = run["z"][ia] >= 10.0
    return m


def dense(run, ia):
    phi = run["phi"][0][:, ia]
    return (phi > 0.59) & (run["z"][ia] >= 10.0)[None, :]


def band(run, ia):
    return cr.band(run, ia, 14.0, 10.0, 30.0)  # compare_runs' default band


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pair", nargs=2, action="append", required=True, metavar=("A", "B"),
                   help="fields files of one speed from two packs")
    p.add_argument("--fit", default="bin/fit")
    p.add_argument("--out")
    a = p.parse_args()
    for fa, fb in a.pair:
        for f in (fa, fb):
            if not os.path.isfile(f):
                fail(f + ": no such file")
    fams = {}
    with tempfile.TemporaryDirectory() as tmp:
        for fa, fb in a.pair:
            for fam, z in law_z(fit_alone(a.fit, fa, tmp), fit_alone(a.fit, fb, tmp)).items():
                fams.setdefault(fam, []).extend(z)
            A, B = cr.load(fa), cr.load(fb)
            for fam, name, sel in (("mu, tip layer (mu(I))", "mu", tip_layer),
                                   ("T, phi > 0.59 (T scaling, viscosity, mu_KT)", "T", dense),
                                   ("phi, phi > 0.59", "phi", dense), ("phi, band", "phi", band),
                                   ("v_theta, band", "v_theta", band)):
                fams.setdefault(fam, []).extend(bin_z(A, B, name, sel))
    lines = ["family\tcompared\trms_z\tk"]
    for fam, z in fams.items():
        z = np.array(z)
        if z.size == 0:
            lines.append("%s\t0\t\t" % fam)
            continue
        rms = float(np.sqrt((z ** 2).mean()))
        lines.append("%s\t%d\t%.2f\t%.2f" % (fam, z.size, rms, max(1.0, rms)))
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if a.out:
        write_text_atomic(a.out, "# replica_scatter.py " +
                          " ".join("--pair %s %s" % tuple(q) for q in a.pair) + "\n" + text)


if __name__ == "__main__":
    main()
