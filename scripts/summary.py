#!/usr/bin/python3
"""Prints where the figures are and the fitted parameters beside the paper's (make demo)."""
import glob
import math
import os
import sys

data = sys.argv[1]
paper = {("mu_I", "mu_s"): math.tan(math.radians(20.1)), ("mu_I", "dmu"): 0.4438,
         ("mu_I", "I0"): 0.55, ("T_scaling", "c"): 1e-4, ("T_scaling", "n"): -3.2,
         ("viscosity", "a"): 0.0085, ("viscosity", "b"): 1.367, ("mu_KT", "alpha3"): 0.68,
         ("mu_KT", "b2"): 0.233, ("temperature", "L_tilde"): 0.522}
rows = {}
path = os.path.join(data, "closures.tsv")
if os.path.exists(path):
    for line in open(path):
        p = line.rstrip("\n").split("\t")
        if line.startswith("#") or len(p) < 5:
            continue
        rows[(p[0], p[1])] = p[2:5]
# alpha3 and b2 are nearly degenerate over one cell's range of phi (bin/fit, fit_muKT): the
# dense term at the fit's pivot phi is what the data determine; the paper's Eq. 33 there
# (phi_c = 0.64, fit's default), listed after b2
if ("mu_KT", "phi_pivot") in rows:
    phi = float(rows[("mu_KT", "phi_pivot")][0])
    mu1 = paper[("mu_KT", "alpha3")] * (0.64 - phi) ** paper[("mu_KT", "b2")]
    items = list(paper.items())
    at = [k for k, _ in items].index(("mu_KT", "b2")) + 1
    paper = dict(items[:at] + [(("mu_KT", "mu1_pivot"), mu1)] + items[at:])
print(f"\nFigures: {os.path.join(data, 'figures')}/")
for f in sorted(glob.glob(os.path.join(data, "figures", "*.png"))):
    print("  " + f)
print(f"\nFitted closures ({path}) beside the paper's values:")
print(f"  {'fit':<12} {'parameter':<10} {'ours':>12} {'+-':>10} {'n':>5} {'paper':>10}")
for (fit, par), ref in paper.items():
    v, se, n = rows.get((fit, par), ["-", "-", "-"])
    print(f"  {fit:<12} {par:<10} {v:>12} {se:>10} {n:>5} {ref:>10.4g}")
if ("mu_KT", "phi_pivot") in rows:
    print(f"  (mu1_pivot: alpha3 (0.64 - phi)^b2 at phi = {phi:.4f}, where the data fix it best;"
          f" alpha3 and b2 correlate at {float(rows[('mu_KT', 'corr_alpha3_b2')][0]):.3f})")
