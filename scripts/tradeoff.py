#!/usr/bin/python3
"""Speed against accuracy (docs/DESIGN.md §11): reads the runs of `make tradeoff` and
writes a TSV, a Markdown table and a Pareto plot (cost against error).

usage: tradeoff.py OUTDIR SCENE   (OUTDIR = out/tradeoff; runs in OUTDIR/<knob>/<value>/V<speed>/s<seed>/)

Every setting is run for several seeds (independent packs) on one schedule fixed in physical
time, so its cost is the knob's. For each setting and observable the seeds are averaged, and
the change against the most accurate setting of the same knob is given relative to it and in
units of the combined standard error,

    z = (x - x_ref) / sqrt(se^2 + se_ref^2),   se = max(internal, seed-to-seed) / sqrt(n_seeds)

with the internal error the fields' own (block) standard errors and the seed-to-seed one the
scatter of the seeds (the larger: a change called significant is robust). Knobs that only
re-average one run (bin, snapshots) share its noise with the reference, so their z is
conservative (the shared noise cancels in the difference but not in the denominator).

Observables, all over the same bins (valid in the run and in the reference) of the bed body
(analysis.zmin <= z <= H - 2 d):
  mu_tip    tau/P in the column next to the vane tip (depth mean)
  A_stress  A of tau/Pm = A (Ri/r)^2 (the paper's Fig. 4 law), least squares over the bins of
            the columns within 6 d of the tip, all depths of the body
  v_prof    v_theta/(Omega Ri) (depth mean) in the columns within 6 d of the tip: relative L2
            distance to the reference, and the rms over columns of z
  T_prof    T/(Omega Ri)^2, the same
  phi_gap   packing fraction over the same columns
  alpha3, b2 of mu_KT, its dense term at the pivot phi (mu1_pivot) and A_over_Ri2 at depth
  3 d: the fitted closure parameters (bin/fit);
  mu_s, dmu, I0 of mu(I) (Eq. 1) where the speeds of TRADE_SPEEDS determine them.
Bins differ between settings of the bin knob: the reference (1 d) is then re-binned onto the
coarser grid (volume weights for stresses, mass weights for velocity and T), so the change is
the bias of the coarse bins, not a comparison of different places.
"""
import functools
import glob
import math
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

KNOBS = {
    "young": "Young's modulus / Pa",
    "dt_fraction": "time step / Rayleigh time",
    "wedge_blades": "blades in the periodic wedge (6 = full cell)",
    "gap": "gap width Ro - Ri / d",
    "snapshots": "snapshots averaged",
    "bin": "averaging bin / d",
    "skin": "Verlet skin / d",
    "contact_law": "normal contact law: 0 hertz (default), 1 hooke (LIGGGHTS stiffness at 0.1 m/s, dt 0.045 t_c)",
    "preset": "recommended settings together: 1 quick look, 2 production (0 = Y 3.4e8, the reference)",
}
# the value of each knob in the default run ($(TRADE)/default/0), shared by every knob
DEFAULTS = {"young": 2e7, "dt_fraction": 0.2, "wedge_blades": 2, "gap": 10, "snapshots": 40,
            "bin": 2, "skin": 0.2, "contact_law": 0, "preset": None}
# which end of each knob is the most accurate (skin changes nothing physical: the default)
MOST_ACCURATE = {"young": max, "dt_fraction": min, "wedge_blades": max, "gap": max,
                 "snapshots": max, "bin": min, "skin": None, "contact_law": None, "preset": min}
BAND = 6.0     # columns within BAND d of the vane tip
FIELDS = ("mu", "tau", "P", "v_theta", "T", "phi")
SCALARS = ("mu_tip", "A_stress", "phi_gap")
PROFILES = ("v_prof", "T_prof")
# (mu1_pivot: the dense term of Eq. 33 at the fit's pivot phi, which the data fix where alpha3
# and b2, nearly degenerate over one cell, move together: bin/fit)
FITTED = (("mu_KT", "alpha3"), ("mu_KT", "b2"), ("mu_KT", "mu1_pivot"),
          ("stress", "A_over_Ri2", "depth=3"), ("mu_I", "mu_s"), ("mu_I", "dmu"), ("mu_I", "I0"))


def scene_value(scene, section, key, default):
    sec = None
    for line in scene.splitlines():
        t = line.split("#")[0].strip()
        if t.startswith("["):
            sec = t.strip("[]").strip()
        elif sec == section and "=" in t and t.split("=")[0].strip() == key:
            return float(t.split("=")[1])
    return default


@functools.lru_cache(maxsize=None)
def load(path):
    """The fields of one run (read once: the default and the references serve many settings;
    callers treat the arrays as read-only)."""
    with h5py.File(path, "r") as f:
        A = {k: f.attrs[k] for k in f.attrs}
        scene = A["scene"].decode() if isinstance(A["scene"], bytes) else str(A["scene"])
        d = float(A["d_mean"])
        o = dict(d=d, Ri=float(A["Ri"]), Ro=float(A["Ro"]), omega=float(A["omega"]),
                 H=float(A["bed_height"]), bin=float(A["bin"]), rho=float(A["rho_p"]), g=float(A["gravity"]),
                 zmin=scene_value(scene, "analysis", "zmin", 2.0) * d, Hm=scene_value(scene, "geometry", "Hm", 5.0) * d,
                 r=f["/grid/r"][()], z=f["/grid/z"][()], re=f["/grid/r_edges"][()], ze=f["/grid/z_edges"][()],
                 valid=f["/fields/valid"][()].astype(bool))
        o["F"] = {k: f["/fields/" + k][()] for k in FIELDS}
        o["S"] = {k: f["/stderr/" + k][()] for k in FIELDS}
    return o


def rebin(ref, run):
    """The reference fields on the run's coarser grid: every fine bin goes to the coarse bin that
    holds its centre (the grids are aligned when the bins are integer multiples: r edges at
    Ri + m b, z edges at m b). Volume weights (exact annulus volumes) for stresses and phi, mass
    weights (phi x volume) for v_theta and T; mu = tau/P of the re-binned stresses; errors
    combined as independent; a coarse bin is valid where every fine bin in it is."""
    if len(ref["re"]) == len(run["re"]) and np.allclose(ref["re"], run["re"]) and np.allclose(ref["ze"], run["ze"]):
        return ref
    k = run["bin"] / ref["bin"]
    if abs(k - round(k)) > 1e-6:
        raise SystemExit(f"tradeoff: bin {run['bin'] / run['d']:g} d is not a multiple of the reference bin")
    ir = np.searchsorted(run["re"], ref["r"]) - 1
    iz = np.searchsorted(run["ze"], ref["z"]) - 1
    ir[(ref["r"] < run["re"][0]) | (ref["r"] > run["re"][-1])] = -1
    iz[(ref["z"] < run["ze"][0]) | (ref["z"] > run["ze"][-1])] = -1
    nr, nz = len(run["r"]), len(run["z"])
    vol = np.outer(0.5 * np.diff(ref["re"] ** 2), np.diff(ref["ze"]))
    out = dict(run, valid=np.ones((nr, nz), bool), F={}, S={}, H=ref["H"])
    count = np.zeros((nr, nz))
    inside = (ir[:, None] >= 0) & (iz[None, :] >= 0)
    I = np.broadcast_to(ir[:, None], vol.shape)[inside]
    J = np.broadcast_to(iz[None, :], vol.shape)[inside]
    np.add.at(count, (I, J), 1)
    bad = np.zeros((nr, nz))
    np.add.at(bad, (I, J), (~ref["valid"][inside]).astype(float))
    out["valid"] = (count > 0) & (bad == 0)
    for key in ("tau", "P", "phi", "v_theta", "T"):
        w = vol * np.maximum(ref["F"]["phi"], 0) if key in ("v_theta", "T") else vol
        x, e = ref["F"][key], ref["S"][key]
        ok = inside & np.isfinite(x) & np.isfinite(e)
        s, s2, sw = np.zeros((nr, nz)), np.zeros((nr, nz)), np.zeros((nr, nz))
        Io, Jo = np.broadcast_to(ir[:, None], vol.shape)[ok], np.broadcast_to(iz[None, :], vol.shape)[ok]
        np.add.at(s, (Io, Jo), (w * x)[ok])
        np.add.at(s2, (Io, Jo), ((w * e) ** 2)[ok])
        np.add.at(sw, (Io, Jo), w[ok])
        with np.errstate(invalid="ignore", divide="ignore"):
            out["F"][key] = s / sw
            out["S"][key] = np.sqrt(s2) / sw
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = out["F"]["tau"] / out["F"]["P"]
        out["F"]["mu"] = mu
        out["S"]["mu"] = np.abs(mu) * np.hypot(out["S"]["tau"] / out["F"]["tau"], out["S"]["P"] / out["F"]["P"])
    return out


def usable(o):
    """bins where every compared field and its error are defined (valid needs a strain rate too)."""
    u = np.ones(o["valid"].shape, bool)
    for k in ("mu", "tau", "P", "phi", "v_theta", "T"):
        u &= np.isfinite(o["F"][k]) & np.isfinite(o["S"][k])
    return u


def observe(run, ref, fallback):
    """Observables (value, se) of a run and of its reference on the coarser of their grids (the
    finer re-binned onto it), over the bins valid there (fallback: the default's grid, for a
    reference of bins too small to be valid anywhere) where both have every field."""
    grid = run if run["bin"] >= ref["bin"] else ref
    if not grid["valid"].any():
        grid = fallback
    run, ref = rebin(run, grid), rebin(ref, grid)
    d, Ri = grid["d"], grid["Ri"]
    r, z = grid["r"], grid["z"]
    H = min(run["H"], ref["H"])
    body = (z >= grid["zmin"]) & (z <= H - 2 * d)
    cols = (r > Ri) & (r - Ri <= BAND * d + 1e-12)
    M = grid["valid"] & usable(run) & usable(ref) & body[None, :] & cols[:, None]
    vt = run["omega"] * Ri
    Pm = 0.6 * run["rho"] * run["g"] * run["Hm"]

    def stats(o):
        F, S = o["F"], o["S"]
        res = {}
        tip = np.where(cols)[0][0]
        m = M[tip]
        n = max(int(m.sum()), 1)
        res["mu_tip"] = (F["mu"][tip, m].mean(), math.sqrt((S["mu"][tip, m] ** 2).sum()) / n) if m.any() else (np.nan, np.nan)
        x = ((Ri / r)[:, None] ** 2 * np.ones_like(z)[None, :])[M]
        y, s = F["tau"][M] / Pm, S["tau"][M] / Pm
        # ordinary least squares with the bins' errors propagated: weights 1/se^2 from 10
        # blocks of few snapshots are noisy, and a weighted fit with noisy weights is biased
        # towards the bins whose error happens to come out small (seen: 20 snapshots moved A by
        # 5 of its own standard errors)
        sxx = (x * x).sum()
        res["A_stress"] = ((x * y).sum() / sxx, math.sqrt((x * x * s * s).sum()) / sxx) if M.any() else (np.nan, np.nan)
        nn = max(int(M.sum()), 1)
        res["phi_gap"] = (F["phi"][M].mean(), math.sqrt((S["phi"][M] ** 2).sum()) / nn)
        for key, field, scale in (("v_prof", "v_theta", vt), ("T_prof", "T", vt**2)):
            v, e = [], []
            for i in np.where(cols)[0]:
                m = M[i]
                if m.any():
                    v.append(F[field][i, m].mean() / scale)
                    e.append(math.sqrt((S[field][i, m] ** 2).sum()) / m.sum() / abs(scale))
                else:
                    v.append(np.nan)
                    e.append(np.nan)
            res[key] = (np.array(v), np.array(e))
        return res

    return stats(run), stats(ref)


def fitted(tsv, V):
    out = {}
    if not os.path.exists(tsv):
        return out
    for line in open(tsv):
        if line.startswith("#"):
            continue
        p = line.rstrip("\n").split("\t")
        if len(p) < 4 or not p[3]:
            continue
        for spec in FITTED:
            fit, par = spec[0], spec[1]
            if p[0] != fit:
                continue
            if len(spec) == 3:
                if p[1] != f"{par}[V={V:g},{spec[2]}]":
                    continue
            elif p[1] != par:
                continue
            out[par] = (float(p[2]), float(p[3]))
    return out


def cost(run_dir, default_dir):
    """particles, steps, wall seconds of the simulation behind a run (averaging-only knobs: the default's)."""
    for dd in (run_dir, default_dir):
        p = os.path.join(dd, "samples.h5")
        if os.path.exists(p) and not os.path.islink(p):
            with h5py.File(p, "r") as f:
                n = f["/particles/radius"].shape[0]
                steps = float(f.attrs["steps"])
                return dict(particles=n, steps=steps, particle_steps=n * steps, wall=float(f.attrs["wall_seconds"]),
                            dt=float(f.attrs["dt"]), steady=int(f.attrs["steady_reached"]))
    return {}


def combine(vals, k=1.0):
    """seed mean and its se = max(k * internal, seed-to-seed) / sqrt(n) of [(x, se)], with k the
    pooled calibration of the internal errors (calibration()); also the seed-to-seed / internal
    ratio of these seeds."""
    vals = [(x, s) for x, s in vals if np.isfinite(x) and np.isfinite(s)]
    if not vals:
        return np.nan, np.nan, 0, np.nan
    x = np.array([v[0] for v in vals])
    s = np.array([v[1] for v in vals])
    n = len(x)
    internal = math.sqrt((s**2).mean())
    external = x.std(ddof=1) if n > 1 else 0.0
    return (x.mean(), max(max(k, 1.0) * internal, external) / math.sqrt(n), n,
            (external / internal if n > 1 and internal > 0 else np.nan))


def combine_profile(vals, k=1.0):
    v = np.array([a for a, _ in vals])
    e = np.array([b for _, b in vals])
    n = len(v)
    mean = np.nanmean(v, axis=0)
    internal = np.sqrt(np.nanmean(e**2, axis=0))
    external = np.nanstd(v, axis=0, ddof=1) if n > 1 else np.zeros_like(mean)
    return mean, np.maximum(max(k, 1.0) * internal, external) / math.sqrt(n)


def calibration(groups):
    """Pooled seed-to-seed / internal error ratio, sqrt(mean of external^2 / internal^2) over
    independent settings with >= 2 seeds: time blocks miss the scatter between packings
    (frozen disorder), so the internal errors of some observables are too small."""
    r2 = []
    for vals in groups:
        vals = [(x, e) for x, e in vals if np.isfinite(x) and np.isfinite(e) and e > 0]
        if len(vals) < 2:
            continue
        x = np.array([v[0] for v in vals])
        e = np.array([v[1] for v in vals])
        r2.append(x.var(ddof=1) / (e**2).mean())
    return (math.sqrt(np.mean(r2)), len(r2)) if r2 else (np.nan, 0)


def calibration_profile(groups):
    r2 = []
    for vals in groups:
        if len(vals) < 2:
            continue
        v = np.array([a for a, _ in vals])
        e = np.array([b for _, b in vals])
        q = np.nanvar(v, axis=0, ddof=1) / np.nanmean(e**2, axis=0)
        r2 += list(q[np.isfinite(q)])
    return (math.sqrt(np.mean(r2)), len(r2)) if r2 else (np.nan, 0)


def self_test():
    """Checks of the analysis on fields with known answers (run by tests/pipeline)."""
    d, Ri, Ro, H = 1e-3, 8e-3, 18e-3, 10e-3

    def cell(b):
        re = np.concatenate(([0.0], np.arange(Ri, Ro + 1e-12, b * d)))
        ze = np.arange(0, H + 1e-12, b * d)
        r, z = 0.5 * (re[1:] + re[:-1]), 0.5 * (ze[1:] + ze[:-1])
        # exact volume-weighted bin means of tau = 2 + 300 r + 50 z, P = 10 + 900 z (Pa), and
        # (phi constant) the mass-weighted ones of v_theta = 0.1 - 5 r, T = 1e-4 r
        def mean_r(c0, c1, r0, r1):   # of c0 + c1 r with weight r
            return (c0 * (r1**2 - r0**2) / 2 + c1 * (r1**3 - r0**3) / 3) / ((r1**2 - r0**2) / 2)
        R0, R1 = re[:-1, None], re[1:, None]
        Z = z[None, :]
        F = dict(tau=mean_r(2 + 50 * Z, 300, R0, R1), P=(10 + 900 * Z) * np.ones_like(R0),
                 phi=np.full((len(r), len(z)), 0.6), v_theta=mean_r(0.1, -5, R0, R1) * np.ones_like(Z),
                 T=mean_r(0, 1e-4, R0, R1) * np.ones_like(Z))
        F["mu"] = F["tau"] / F["P"]
        S = {k: 0.01 * np.abs(v) + 1e-9 for k, v in F.items()}
        return dict(d=d, Ri=Ri, Ro=Ro, omega=10.0, H=H, bin=b * d, rho=2400, g=9.81, zmin=2 * d, Hm=5 * d,
                    r=r, z=z, re=re, ze=ze, valid=np.ones((len(r), len(z)), bool), F=F, S=S)

    fine, coarse = cell(1), cell(2)
    fine["valid"][:] = False                       # bins of 1 d have no strain rate
    rb = rebin(fine, coarse)
    for k in ("tau", "P", "v_theta", "T", "mu"):
        m = np.isfinite(coarse["F"][k])
        err = np.max(np.abs(rb["F"][k][m] - coarse["F"][k][m]) / np.abs(coarse["F"][k][m]))
        assert err < 1e-12, f"rebin {k}: {err}"
    assert not rb["valid"].any(), "rebin: a coarse bin made of invalid fine bins must be invalid"
    a, b = observe(coarse, fine, coarse)
    for k in SCALARS:
        # A is a weighted fit of a law the synthetic tau does not follow: the re-binned errors
        # (other weights) move it slightly; the others are plain means
        tol = 1e-3 if k == "A_stress" else 1e-12
        assert abs(a[k][0] - b[k][0]) <= tol * abs(b[k][0]), f"observe {k}: {a[k][0]} vs {b[k][0]}"
    # mu at the tip: the tip column [Ri, Ri + 2 d], body rows z in [2 d, H - 2 d]
    zb = (coarse["z"] >= 2 * d) & (coarse["z"] <= H - 2 * d)
    assert abs(a["mu_tip"][0] - coarse["F"]["mu"][1, zb].mean()) < 1e-14
    x, se, n, cal = combine([(1.0, 0.1), (1.2, 0.1), (0.8, 0.1)])
    assert abs(x - 1.0) < 1e-15 and n == 3 and abs(se - 0.2 / math.sqrt(3)) < 1e-12 and abs(cal - 2.0) < 1e-12
    x, se, n, cal = combine([(1.0, 0.5), (1.01, 0.5)])
    assert abs(se - 0.5 / math.sqrt(2)) < 1e-12
    kk, ng = calibration([[(1.0, 0.1), (1.2, 0.1), (0.8, 0.1)], [(5.0, 1.0)]])
    assert abs(kk - 2.0) < 1e-12 and ng == 1, f"calibration {kk} {ng}"
    x, se, n, cal = combine([(1.0, 0.1), (1.01, 0.1)], 3.0)     # scaled internal wins
    assert abs(se - 0.3 / math.sqrt(2)) < 1e-12
    print("tradeoff self-test passed")


def main():
    if sys.argv[1:] == ["--self-test"]:
        return self_test()
    top = sys.argv[1]
    default = os.path.join(top, "default", "0")
    speeds = sorted({float(os.path.basename(p)[1:]) for p in glob.glob(os.path.join(default, "V*"))})
    if not speeds:
        raise SystemExit("tradeoff: no default run under " + default)
    V = speeds[0]
    seeds = sorted({int(os.path.basename(p)[1:]) for p in glob.glob(os.path.join(default, f"V{V:g}", "s*"))})
    study = {}
    for knob in KNOBS:
        settings = {float(DEFAULTS[knob]): default} if DEFAULTS[knob] is not None else {}
        for p in glob.glob(os.path.join(top, knob, "*")):
            settings[float(os.path.basename(p))] = p
        if knob == "preset":
            if not settings:
                continue
            settings[0.0] = os.path.join(top, "young", "3.4e8")
        values = sorted(settings)
        pick = MOST_ACCURATE[knob]
        refv = pick(values) if pick else float(DEFAULTS[knob])
        # per seed: fields of the run and of the reference, fitted parameters
        per = {v: dict(obs=[], refobs=[], fit=[], cost=[], failed=[]) for v in values}
        for s in seeds:
            rdir = os.path.join(settings[refv], f"V{V:g}", f"s{s}")
            if not os.path.exists(os.path.join(rdir, "fields.h5")):
                continue
            ref = load(os.path.join(rdir, "fields.h5"))
            for v in values:
                vdir = os.path.join(settings[v], f"V{V:g}", f"s{s}")
                if os.path.exists(os.path.join(vdir, "failed.txt")):
                    per[v]["failed"].append(open(os.path.join(vdir, "failed.txt")).read().strip())
                    continue
                if not os.path.exists(os.path.join(vdir, "fields.h5")):
                    continue
                run = load(os.path.join(vdir, "fields.h5"))
                a, b = observe(run, ref, load(os.path.join(default, f"V{V:g}", f"s{s}", "fields.h5")))
                per[v]["obs"].append(a)
                per[v]["refobs"].append(b)
                per[v]["fit"].append(fitted(os.path.join(settings[v], f"s{s}", "closures.tsv"), V))
                per[v]["cost"].append(cost(vdir, os.path.join(default, f"V{V:g}", f"s{s}")))
        study[knob] = (values, refv, pick, per)
    # pooled calibration of the internal errors over the runs that are independent simulations
    # (the averaging-only knobs reuse the default run; the default counts once)
    groups = [(knob, v) for knob in study if knob not in ("bin", "snapshots") for v in study[knob][0]
              if knob == "young" or (knob != "preset" and v != DEFAULTS[knob]) or (knob == "preset" and v > 0)]
    K = {}
    for key in SCALARS:
        K[key] = calibration([[o[key] for o in study[kn][3][v]["obs"]] for kn, v in groups])
    for key in PROFILES:
        K[key] = calibration_profile([[o[key] for o in study[kn][3][v]["obs"]] for kn, v in groups])
    for spec in FITTED:
        K[spec[1]] = calibration([[f[spec[1]] for f in study[kn][3][v]["fit"] if spec[1] in f] for kn, v in groups])
    k = {key: (val if np.isfinite(val) else 1.0) for key, (val, _) in K.items()}
    rows = []
    for knob in KNOBS:
        if knob not in study:
            continue
        values, refv, pick, per = study[knob]
        for v in values:
            P = per[v]
            row = dict(knob=knob, value=v, reference=refv, seeds=len(P["obs"]),
                       failed=P["failed"][0] if P["failed"] else "")
            if P["cost"]:
                for c in ("particles", "steps", "particle_steps", "wall", "dt"):
                    row[c] = float(np.mean([c_[c] for c_ in P["cost"]]))
                row["steady"] = sum(c_["steady"] for c_ in P["cost"])
            if P["obs"]:
                for key in SCALARS:
                    x, se, n, _ = combine([o[key] for o in P["obs"]], k[key])
                    xr, ser, _, _ = combine([o[key] for o in P["refobs"]], k[key])
                    row[key], row[key + "_se"] = x, se
                    row[key + "_rel"] = (x - xr) / abs(xr) if xr else np.nan
                    row[key + "_z"] = 0.0 if v == refv else (x - xr) / math.hypot(se, ser)
                for key in PROFILES:
                    m, e = combine_profile([o[key] for o in P["obs"]], k[key])
                    mr, er = combine_profile([o[key] for o in P["refobs"]], k[key])
                    zz = (m - mr) / np.sqrt(e**2 + er**2)
                    zz = zz[np.isfinite(zz)]
                    row[key + "_z"] = 0.0 if v == refv else (float(np.sqrt(np.mean(zz**2))) if zz.size else np.nan)
                    # relative L2 distance over the columns of the band
                    ok = np.isfinite(m) & np.isfinite(mr)
                    row[key + "_rel"] = (float(np.sqrt(((m - mr)[ok] ** 2).sum() / (mr[ok] ** 2).sum()))
                                         if ok.any() else np.nan)
            rows.append(row)
        # fitted parameters: reference = the most accurate setting of the knob that has the fit
        # (bins of 1 d have no valid bin, so no fit: their knob's reference is then 2 d)
        order = sorted(values, reverse=pick is max) if pick else [refv] + [v for v in values if v != refv]
        for spec in FITTED:
            par = spec[1]
            fref = next((v for v in order if any(par in f for f in per[v]["fit"])), None)
            xr, ser, nr_, _ = combine([f[par] for f in per[fref]["fit"] if par in f], k[par]) if fref is not None else (np.nan,) * 4
            for row in [r_ for r_ in rows if r_["knob"] == knob]:
                x, se, n, _ = combine([f[par] for f in per[row["value"]]["fit"] if par in f], k[par])
                row[par], row[par + "_n"] = x, n
                row[par + "_z"] = ((0.0 if row["value"] == fref else (x - xr) / math.hypot(se, ser))
                                   if n and nr_ else np.nan)
    cols = ["knob", "value", "reference", "seeds", "particles", "steps", "particle_steps", "wall", "dt", "steady"]
    for key in SCALARS:
        cols += [key, key + "_se", key + "_rel", key + "_z"]
    for key in PROFILES:
        cols += [key + "_rel", key + "_z"]
    for spec in FITTED:
        cols += [spec[1], spec[1] + "_n", spec[1] + "_z"]
    cols += ["failed"]
    with open(os.path.join(top, "tradeoff.tsv"), "w") as f:
        f.write(f"# vanecell make tradeoff: small cell, V = {V:g}, seeds {' '.join(map(str, seeds))}; "
                "z = change / combined standard error against the knob's reference setting\n")
        f.write("\t".join(cols) + "\n")
        for r in rows:
            f.write("\t".join(r[c] if isinstance(r.get(c), str) else f"{r.get(c, np.nan):.6g}" for c in cols) + "\n")

    def zf(r, k):
        z = r.get(k + "_z", np.nan)
        return "" if not np.isfinite(z) else f"{z:+.1f}"

    def vz(r, k, spec):
        x = r.get(k, np.nan)
        return "-" if not np.isfinite(x) else f"{x:{spec}} ({zf(r, k)})"

    with open(os.path.join(top, "tradeoff.md"), "w") as f:
        f.write(f"Small cell, V = {V:g}, {len(seeds)} seeds; each cell: change against the knob's reference "
                "setting, relative (%) and in standard errors (z); profiles: rms z over the columns within 6 d of the tip.\n\n")
        f.write("| knob | value | ref | N | particle-steps | wall s | mu_tip | dmu % (z) | A | dA % (z) | phi | dphi % (z) "
                "| v L2 % (rms z) | T L2 % (rms z) | alpha3 (z) | b2 (z) | mu1 at pivot (z) |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            if r["failed"] and not r["seeds"]:
                f.write(f"| {r['knob']} | {r['value']:g} | {r['reference']:g} | | | | failed: {r['failed'].replace('|', '/')} "
                        "| | | | | | | | | | |\n")
                continue
            if not r["seeds"]:
                continue
            f.write(f"| {r['knob']} | {r['value']:g} | {r['reference']:g} | {r.get('particles', 0):.0f} | "
                    f"{r.get('particle_steps', np.nan):.3g} | {r.get('wall', np.nan):.0f} | "
                    f"{r['mu_tip']:.3f} | {100 * r['mu_tip_rel']:+.1f} ({zf(r, 'mu_tip')}) | "
                    f"{r['A_stress']:.3f} | {100 * r['A_stress_rel']:+.1f} ({zf(r, 'A_stress')}) | "
                    f"{r['phi_gap']:.3f} | {100 * r['phi_gap_rel']:+.2f} ({zf(r, 'phi_gap')}) | "
                    f"{100 * r['v_prof_rel']:.1f} ({r['v_prof_z']:.1f}) | {100 * r['T_prof_rel']:.0f} ({r['T_prof_z']:.1f}) | "
                    f"{vz(r, 'alpha3', '.2f')} | {vz(r, 'b2', '.3f')} | {vz(r, 'mu1_pivot', '.4f')} |\n")
        f.write("\nSeed-to-seed scatter / internal (time-block or fit) standard error, pooled over the independent "
                "settings (the internal errors are scaled up by this factor where it exceeds 1): " +
                ", ".join(f"{key} {val:.2f} ({n})" for key, (val, n) in K.items() if n) + "\n")
        nmu = sum(1 for r in rows if r.get("mu_s_n", 0))
        f.write(f"mu(I) of Eq. 1 determined in {nmu} of {len(rows)} settings (speeds: {' '.join(f'{s:g}' for s in speeds)}).\n")
    fig, axs = plt.subplots(1, 2, figsize=(12, 5))
    for knob in KNOBS:
        rr = [r for r in rows if r["knob"] == knob and r["seeds"] and r["value"] != r["reference"]]
        if not rr:
            continue
        c = [r.get("particle_steps", np.nan) for r in rr]
        err = [np.nanmax([abs(r["mu_tip_z"]), abs(r["A_stress_z"]), r["v_prof_z"], r["T_prof_z"]]) for r in rr]
        rel = [np.nanmax([abs(r["mu_tip_rel"]), abs(r["A_stress_rel"]), r["v_prof_rel"], r["T_prof_rel"]]) * 100 for r in rr]
        for ax, y in zip(axs, (err, rel)):
            ax.plot(c, y, "o-", label=knob)
            for r, cc, e in zip(rr, c, y):
                ax.annotate(f"{r['value']:g}", (cc, e), fontsize=7)
    axs[0].axhline(2, ls=":", color="gray", label="2 standard errors")
    axs[0].set(xscale="log", yscale="log", xlabel="particle-steps of simulate",
               ylabel="largest |change| vs the knob's reference / standard errors",
               title=f"Speed against accuracy (small cell, V = {V:g}, {len(seeds)} seeds)")
    axs[1].set(xscale="log", yscale="log", xlabel="particle-steps of simulate",
               ylabel="largest |relative change| of mu_tip, A, v (L2), T (L2) / %", title="the same, relative")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(top, "tradeoff." + ext), dpi=110)
    print(open(os.path.join(top, "tradeoff.md")).read())


if __name__ == "__main__":
    main()
