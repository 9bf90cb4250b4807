#!/usr/bin/python3
"""The local rheology (shear boxes, chutes) against the vane's, from committed results only.

  local_figures.py --local data/results/local --vane data/results/paper-wedge --out DIR

--local holds <condition>/whole.h5 (the whole-box fields of each shear condition),
chute_a<angle>/layers.h5 (each chute's layers in height; its bulk layers are the valid ones),
closures.tsv (`fit` over the boxes), closures_chute.tsv (over the chutes) and
phi_c/closures_<phi_c>.tsv (the boxes refitted at other phi_c); --vane the paper wedge's
V*/fields.h5 (the seven speeds) and closures.tsv. Four figures into DIR:
  local_mu_I.png  mu against I: boxes, chutes, their Eq. 1 fits, the vane's fit, the paper's;
  local_figD1.png the paper's Fig. D.1: eta sqrt(T)/(P d) against 1 - phi/phi_c, the vane's
                  bins of all speeds, the boxes, the chutes, the paper's dashed fit
                  a (1 - phi/phi_c)^-b (the model of the paper's Ref. [25] is not drawn: its
                  formula is not in the paper, and no stored source gave it);
  local_T.png     T/(gamma_dot d)^2 against phi_c - phi: the vane's bins, boxes, chutes, the
                  paper's law c (phi_c - phi)^n;
  local_phic.png  the boxes' exponents n (T scaling) and b (Eq. 15) against the phi_c the
                  fits assume, beside the vane's and the paper's.
phi_c = 0.64 and the paper's constants as in fit (docs/methods.md). A failure is one line
`local_figures: error: ...` and exit status 1.
"""
import argparse
import glob
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PHI_C = 0.64
PAPER_MU = (np.tan(np.radians(20.1)), 0.4438, 0.55)
PAPER_VISC = (0.0085, 1.367)
PAPER_T = (1e-4, -3.2)


def fail(msg):
    print("local_figures: error: " + msg, file=sys.stderr)
    sys.exit(1)


def closures(path):
    """{(fit, parameter): (value, stderr)} of a closures.tsv."""
    out = {}
    for line in open(path):
        if line.startswith("#"):
            continue
        p = line.rstrip("\n").split("\t")
        if len(p) >= 3:
            out[(p[0], p[1])] = (float(p[2]), float(p[3]) if len(p) > 3 and p[3] else np.nan)
    return out


def points(paths, valid_groups=("rheology", "kinetic")):
    """Every bin valid in the groups, as arrays of phi, I, mu, T, gamma_dot, eta, P, d, se_mu."""
    cols = {k: [] for k in ("phi", "I", "mu", "T", "gamma_dot", "eta", "P", "se_mu", "d")}
    for p in paths:
        with h5py.File(p, "r") as f:
            ok = np.ones(f["fields/phi"].shape, bool)
            for g in valid_groups:
                ok &= f["valid/" + g][...].astype(bool)
            d = float(f.attrs["d_mean"])
            for k in ("phi", "I", "mu", "T", "gamma_dot", "eta", "P"):
                cols[k].append(f["fields/" + k][...][ok])
            cols["se_mu"].append(f["stderr/mu"][...][ok])
            cols["d"].append(np.full(int(ok.sum()), d))
    return {k: np.concatenate(v) if v else np.array([]) for k, v in cols.items()}


def mu_I(I, ms, dm, I0):
    return ms + dm / (1 + I0 / I)


def save(fig, ax, xlabel, ylabel, path, logy=True):
    """Log axes (y too unless logy is False), labels and legend; the figure to path."""
    ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--local", required=True)
    ap.add_argument("--vane", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    boxes = sorted(glob.glob(os.path.join(a.local, "*", "whole.h5")))
    if not boxes:
        fail(a.local + ": no <condition>/whole.h5")
    vane = sorted(glob.glob(os.path.join(a.vane, "V*", "fields.h5")))
    if not vane:
        fail(a.vane + ": no V*/fields.h5")
    for p in (os.path.join(a.local, "closures.tsv"), os.path.join(a.vane, "closures.tsv")):
        if not os.path.exists(p):
            fail(p + ": missing")
    lc = closures(os.path.join(a.local, "closures.tsv"))
    vc = closures(os.path.join(a.vane, "closures.tsv"))
    chute_paths = sorted(glob.glob(os.path.join(a.local, "chute_a*", "layers.h5")))
    cc_path = os.path.join(a.local, "closures_chute.tsv")
    cc = closures(cc_path) if os.path.exists(cc_path) else {}
    os.makedirs(a.out, exist_ok=True)
    box = points(boxes)
    van = points(vane)
    chu = points(chute_paths)

    # mu(I)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.errorbar(box["I"], box["mu"], yerr=box["se_mu"], fmt="o", color="C3", ms=5,
                label="shear box (whole box)")
    if len(chu["I"]):
        ax.errorbar(chu["I"], chu["mu"], yerr=chu["se_mu"], fmt="s", color="C2", ms=4,
                    label="chute (bulk layers)")
    I = np.logspace(-3.5, 0.2, 200)
    if ("mu_I", "mu_s") in lc:
        p = [lc[("mu_I", k)][0] for k in ("mu_s", "dmu", "I0")]
        ax.plot(I, mu_I(I, *p), "C3-", lw=1, label="Eq. 1, boxes: mu_s %.3f" % p[0])
    if ("mu_I", "mu_s") in cc:
        p = [cc[("mu_I", k)][0] for k in ("mu_s", "dmu", "I0")]
        ax.plot(I, mu_I(I, *p), "C2-", lw=1, label="Eq. 1, chutes: mu_s %.3f" % p[0])
    if ("mu_I", "mu_s") in vc:
        p = [vc[("mu_I", k)][0] for k in ("mu_s", "dmu", "I0")]
        ax.plot(I, mu_I(I, *p), "C0-", lw=1, label="Eq. 1, vane tip layer: mu_s %.3f" % p[0])
    ax.plot(I, mu_I(I, *PAPER_MU), "k--", lw=1, label="paper (Eq. 1)")
    save(fig, ax, "I", "mu = tau / P", os.path.join(a.out, "local_mu_I.png"), logy=False)

    # Fig. D.1
    def scaled_viscosity(s):
        return s["eta"] * np.sqrt(s["T"]) / (s["P"] * s["d"])

    fig, ax = plt.subplots(figsize=(5.5, 4))
    m = (van["phi"] > 0.5) & (van["phi"] < PHI_C) & (van["T"] > 0)  # (the dense region, as Fig. D.1)
    ax.plot(1 - van["phi"][m] / PHI_C, scaled_viscosity(van)[m], ".", color="0.6", ms=2,
            label="vane, all speeds (bins)")
    ax.plot(1 - box["phi"] / PHI_C, scaled_viscosity(box), "o", color="C3", ms=5,
            label="shear box")
    if len(chu["phi"]):
        ax.plot(1 - chu["phi"] / PHI_C, scaled_viscosity(chu), "s", color="C2", ms=4,
                label="chute (bulk layers)")
    x = np.logspace(-2.5, np.log10(0.5), 100)
    ax.plot(x, PAPER_VISC[0] * x ** (-PAPER_VISC[1]), "k--", lw=1, label="paper, a (1 - phi/phi_c)^-b")
    save(fig, ax, "1 - phi / phi_c", "eta sqrt(T) / (P d)", os.path.join(a.out, "local_figD1.png"))

    # T scaling
    def scaled_T(s):
        return s["T"] / (s["gamma_dot"] * s["d"]) ** 2

    fig, ax = plt.subplots(figsize=(5.5, 4))
    m = (van["phi"] > 0.5) & (van["phi"] < PHI_C)
    ax.plot(PHI_C - van["phi"][m], scaled_T(van)[m], ".", color="0.6", ms=2, label="vane, all speeds (bins)")
    ax.plot(PHI_C - box["phi"], scaled_T(box), "o", color="C3", ms=5, label="shear box")
    if len(chu["phi"]):
        ax.plot(PHI_C - chu["phi"], scaled_T(chu), "s", color="C2", ms=4, label="chute (bulk layers)")
    x = np.logspace(-2.3, np.log10(0.15), 100)
    ax.plot(x, PAPER_T[0] * x ** PAPER_T[1], "k--", lw=1, label="paper, c (phi_c - phi)^n")
    save(fig, ax, "phi_c - phi", "T / (gamma_dot d)^2", os.path.join(a.out, "local_T.png"))

    # the exponents against the phi_c the fits assume
    scan = []
    for p in glob.glob(os.path.join(a.local, "phi_c", "closures_*.tsv")):
        pc = float(os.path.basename(p)[len("closures_"):-len(".tsv")])
        c = closures(p)
        scan.append((pc, c.get(("T_scaling", "n"), (np.nan, np.nan)),
                     c.get(("viscosity", "b"), (np.nan, np.nan))))
    scan.sort()
    if scan:
        fig, ax = plt.subplots(1, 2, figsize=(8, 3.5))
        pcs = [x[0] for x in scan]
        for k, (name, key, paper, col) in enumerate(
                (("n (T scaling)", ("T_scaling", "n"), PAPER_T[1], 1),
                 ("b (Eq. 15)", ("viscosity", "b"), PAPER_VISC[1], 2))):
            ax[k].errorbar(pcs, [x[col][0] for x in scan], yerr=[x[col][1] for x in scan], fmt="o-",
                           color="C3", ms=4, label="shear boxes")
            if key in vc:
                ax[k].axhline(vc[key][0], color="C0", lw=1, label="vane (phi_c 0.64)")
            ax[k].axhline(paper, color="k", ls="--", lw=1, label="paper")
            ax[k].set_xlabel("phi_c assumed by the fit")
            ax[k].set_ylabel(name)
            ax[k].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "local_phic.png"), dpi=120)
        plt.close(fig)
    print("local_figures: %d boxes, %d chute layers, %d vane bins, %d phi_c: figures in %s" %
          (len(boxes), len(chu["phi"]), len(van["phi"]), len(scan), a.out))


if __name__ == "__main__":
    main()
