#!/usr/bin/python3
"""The paper's three ambiguities measured on committed results (docs/paper-choices.md).

  paper_choices.py --results DIR [--table NAME ...]

DIR holds V<speed>/fields.h5 (as in `make figures RESULTS=DIR`); fields_bin1.2.h5 beside a speed's
fields is used where present, DIR/previous/V0.04/fields.h5 (the previous campaign's run of the
fastest speed, from another pack) where present, DIR/closures.tsv (made by `bin/fit`) for the check table.

Every number is refitted here from the fields, the way `bin/fit` fits it (fit/fits.cpp,
fit/temperature.cpp, common/velocity_profile.cpp, common/profile_solver.cpp): the same bins,
validity groups and standard errors, weighted least squares on the quantity itself, standard
errors from the bins' own errors (not scaled by the reduced chi^2). The `check` table compares
the rows of our reading with closures.tsv.

Tables (TSV, each after a line "## <name>: <what it is>"; "-" where a fit has no points):
  H         A/Ri^2 of tau/Pm = A/r^2, slip and band width at H = 20, 25, 30 d, for two readings:
            ours (depth below the free surface, `bin/fit`'s) and height (above the bottom)
  H_L       L~ of Eq. 45 at the middle level (25 d) for both readings
  check     our reading against closures.tsv: relative difference of every value
  slip      v_theta(Ri)/(Omega Ri) per speed by each definition, depth 25 d unless named
  slip_profile the paper's two velocity profiles of Fig. 3 at our bin centres, beside ours
  slip_fit  the coefficients of the paper's two profiles against our weighted and unweighted fits
  L_speeds  L~ per speed (depth 25 d) with its error, T-only error, reduced chi^2
  L_combined one L~ over several speeds, by several weightings
  L_trend   the slope of L~ against log10 V, and the two runs of V = 0.04 compared
Errors are one line "paper_choices: error: ..." and exit status 1.
"""
import argparse
import glob
import math
import os
import sys

PAPER_SLIP = (0.62, 0.706)  # the paper's "slippery coefficient varying from 0.62 to 0.706"
PAPER_L = 0.522             # its L~ of Fig. 11
LEVELS = (20.0, 25.0, 30.0)  # "H = 20dp, H = 25dp and H = 30dp"
DT = 4.0                     # D_T of Eq. 45 (fit's default)


def fail(msg):
    print("paper_choices: error: " + msg, file=sys.stderr)
    sys.exit(1)


try:
    import h5py
    import numpy as np
    from scipy.linalg import solve_banded
    from scipy.optimize import least_squares, minimize_scalar
except ImportError as e:  # pragma: no cover
    fail("needs h5py, numpy and scipy (run it with /usr/bin/python3): " + str(e))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from results import parse_toml, text  # noqa: E402  (the one reader of a scene and a string attribute)


# ---- fields ------------------------------------------------------------------------------

def scene_Hm(toml):
    """geometry.Hm of the scene TOML (d)."""
    try:
        return float(parse_toml(toml)["geometry"]["Hm"])
    except (KeyError, ValueError):
        raise ValueError("no geometry.Hm in the scene attribute")


class Fields:
    """What the fits read from one fields file (fit/fields_input.cpp)."""

    NAMES = ("v_theta", "tau", "T")

    def __init__(self, path):
        self.path = path
        try:
            f = h5py.File(path, "r")
        except OSError as e:
            fail(f"{path}: cannot open: {e}")
        with f:
            try:
                a = f.attrs
                self.speed = float(a["speed"])
                self.omega = float(a["omega"])
                self.d = float(a["d_mean"])
                self.rho = float(a["rho_p"])
                self.g = float(a["gravity"])
                self.Ri = float(a["Ri"])
                self.Ro = float(a["Ro"])
                self.bed = float(a["bed_height"])
                self.bin = float(a["bin"])
                self.window = float(a["window"])
                self.Hm = scene_Hm(text(a["scene"]))
                self.r = f["grid/r"][:]
                self.z = f["grid/z"][:]
                self.f = {k: f["fields/" + k][:] for k in self.NAMES}
                self.se = {k: f["stderr/" + k][:] for k in self.NAMES}
                self.valid = {k: f["valid/" + k][:].astype(bool)
                              for k in ("density", "stress", "kinetic")}
            except (KeyError, ValueError) as e:
                fail(f"{path}: not a fields file of schema 2: {e}")
        self.i0 = int(np.argmax(self.r > self.Ri))
        self.Pm = 0.6 * self.rho * self.g * self.Hm * self.d
        self.vt = self.omega * self.Ri

    # A level of the grid: [(row, weight)], and what it is
    def depth_row(self, depth_d):
        """FieldsData::row_at_depth: the row nearest to depth_d below the free surface."""
        zt = self.bed - depth_d * self.d
        j = int(np.argmin(np.abs(self.z - zt)))
        if abs(self.z[j] - zt) > 0.5 * self.bin * (1 + 1e-9):
            return None
        return [(j, 1.0)]

    def height_row(self, h_d):
        """The level h_d above the bottom: its row where a bin centre lies there, else the
        linear interpolation between the two rows either side (H = 20, 30 d fall on edges of
        2 d bins aligned on z = 0)."""
        zt = h_d * self.d
        k = int(np.searchsorted(self.z, zt))
        if k < len(self.z) and abs(self.z[k] - zt) < 1e-6 * self.d:
            return [(k, 1.0)]
        if k == 0 or k >= len(self.z):
            return None
        t = (zt - self.z[k - 1]) / (self.z[k] - self.z[k - 1])
        return [(k - 1, 1.0 - t), (k, t)]

    def level(self, rows, name, group):
        """Field, error and validity along r at a level (weighted rows)."""
        v = sum(w * self.f[name][:, j] for j, w in rows)
        s = np.sqrt(sum((w * self.se[name][:, j]) ** 2 for j, w in rows))
        ok = np.logical_and.reduce([self.valid[group][:, j] for j, _ in rows])
        return v, s, ok

    def z_of(self, rows):
        return sum(w * self.z[j] for j, w in rows) / self.d


# ---- fits (fit/fits.cpp) -----------------------------------------------------------------

class NoFit(Exception):
    pass


def stress_fit(F, rows):
    tau, se, ok = F.level(rows, "tau", "stress")
    idx = [i for i in range(F.i0, len(F.r)) if ok[i]]
    if len(idx) < 2:
        raise NoFit(f"stress: too few points ({len(idx)})")
    q = (F.Ri / F.r[idx]) ** 2
    y = tau[idx] / F.Pm
    s = se[idx] / F.Pm
    w = 1 / s ** 2
    A = np.sum(w * y * q) / np.sum(w * q * q)  # linear in A: the least-squares optimum
    chi2 = float(np.sum(((y - A * q) / s) ** 2))
    return dict(A=A, A_se=1 / math.sqrt(np.sum(w * q * q)), chi2_red=chi2 / (len(idx) - 1),
                n=len(idx))


def velocity_points(F, rows):
    """FieldsData::velocity_profile: bins from the tip column outwards where `density` is
    valid, up to the first with v_theta <= 0."""
    v, se, ok = F.level(rows, "v_theta", "density")
    vref = F.vt
    x, u, s = [], [], []
    for i in range(F.i0, len(F.r)):
        if not ok[i]:
            continue
        if not v[i] > 0:
            break
        x.append((F.r[i] - F.Ri) / (F.Ro - F.Ri))
        u.append(v[i] / vref)
        s.append(se[i] / vref)
    return np.array(x), np.array(u), np.array(s)


def nls(model, jac, p0, y, s):
    """Weighted least squares (Levenberg-Marquardt), covariance (J^T J)^-1 of the weighted
    Jacobian at the solution (unscaled, as common/nls.cpp)."""
    res = least_squares(lambda p: (model(p) - y) / s, p0, jac=lambda p: jac(p) / s[:, None],
                        method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    J = res.jac
    cov = np.linalg.inv(J.T @ J)
    chi2 = float(np.sum(res.fun ** 2))
    return res.x, cov, chi2


def velocity_fit(x, u, s, form="gauss"):
    """v/vref = exp(c0 + c1 x + c2 x^2) (or c2 = 0), started from the log-linear regression."""
    k = 3 if form == "gauss" else 2
    if len(x) < k + 1:
        raise NoFit(f"velocity: too few points ({len(x)})")
    X = np.vstack([x ** m for m in range(k)]).T
    ls = s / u
    p0 = np.linalg.lstsq(X / ls[:, None], np.log(u) / ls, rcond=None)[0]
    model = lambda p: np.exp(X @ p)
    jac = lambda p: model(p)[:, None] * X
    p, cov, chi2 = nls(model, jac, p0, u, s)
    return p, cov, chi2, len(x)


def band_x(c1, c2):
    L = math.log(0.01)
    disc = c1 * c1 + 4 * c2 * L
    if not disc >= 0:
        return float("nan")
    den = c1 - math.sqrt(disc)
    if not den < 0:
        return float("nan")
    x = 2 * L / den
    return x if 0 < x <= 1 else float("nan")


def band_width(p, cov, gap):
    c1, c2 = p[1], p[2]
    x = band_x(c1, c2)
    if not math.isfinite(x):
        return float("nan"), float("nan")
    h1, h2 = 1e-6 * max(1, abs(c1)), 1e-6 * max(1, abs(c2))
    g1 = (band_x(c1 + h1, c2) - band_x(c1 - h1, c2)) / (2 * h1)
    g2 = (band_x(c1, c2 + h2) - band_x(c1, c2 - h2)) / (2 * h2)
    var = g1 * g1 * cov[1, 1] + 2 * g1 * g2 * cov[1, 2] + g2 * g2 * cov[2, 2]
    return x * gap, math.sqrt(var) * gap


def velocity_row(F, rows, weighted=True):
    """The Gaussian-exponential fit of a level (fit's), or with equal weights on v/(Omega Ri)
    (weighted=False: an ordinary least-squares curve fit, covariance scaled by chi2_red)."""
    x, u, s = velocity_points(F, rows)
    if not weighted:
        s = np.ones_like(u)
    p, cov, chi2, n = velocity_fit(x, u, s)
    if not weighted:
        cov = cov * chi2 / (n - 3)
    bw, bw_se = band_width(p, cov, (F.Ro - F.Ri) / F.d)
    slip = math.exp(p[0])
    return dict(c=p, cov=cov, slip=slip, slip_se=slip * math.sqrt(cov[0, 0]), bw=bw, bw_se=bw_se,
                n=n, chi2_red=chi2 / (n - 3))


# ---- Eq. 45 and the L~ fit (common/profile_solver.cpp) -------------------------------------

class Eq45:
    """(r~ d/dr~(v/r~))^2 + D_T/r~ d/dr~(r~ dT/dr~) - T/L~ = 0, T(Ri) = T0, T'(Ro) = 0, on the
    vertex-centred finite volumes of the C++ solver (same grid map, same stencil)."""

    def __init__(self, Ri, Ro, c, vref, T0, r_dem, T_dem, T_err):
        self.Ri, self.Ro, self.c, self.vref, self.T0 = Ri, Ro, np.asarray(c, float), vref, T0
        self.r_dem, self.T_dem = np.asarray(r_dem), np.asarray(T_dem)
        self.w = 1.0 / np.asarray(T_err) if T_err is not None else np.ones(len(r_dem))
        self.grid = None

    def source(self, r):
        W = self.Ro - self.Ri
        x = (r - self.Ri) / W
        c0, c1, c2 = self.c
        v = self.vref * np.exp(c0 + c1 * x + c2 * x * x)
        return (v * ((c1 + 2 * c2 * x) / W - 1 / r)) ** 2

    def stretch(self, L):
        return min(12.0, math.log(max(1.0, (self.Ro - self.Ri) / (4 * math.sqrt(DT * L)))))

    def solve(self, L, a, N):
        W = self.Ro - self.Ri
        xi = np.arange(N + 1) / N
        r = self.Ri + W * (np.expm1(a * xi) / math.expm1(a) if a >= 1e-12 else xi)
        r[0], r[-1] = self.Ri, self.Ro
        rf = 0.5 * (r[:-1] + r[1:])
        hf = np.diff(r)
        hi = np.append(rf[1:], r[-1])
        vol = 0.5 * (hi ** 2 - rf ** 2)  # nodes 1..N
        g = DT * rf / hf                  # face conductances, faces 0..N-1
        gl = g
        gr = np.append(g[1:], 0.0)
        b = gl + gr + vol / L
        f = np.maximum(0.0, self.source(r[1:])) * vol
        f[0] += gl[0] * self.T0
        ab = np.zeros((3, N))
        ab[0, 1:] = -gr[:-1]
        ab[1] = b
        ab[2, :-1] = -gl[1:]
        T = np.concatenate([[self.T0], solve_banded((1, 1), ab, f)])
        return r, T

    def auto(self, L, tol=1e-6):
        """Refine from 32 cells until the Richardson estimate is below tol max T."""
        a, N = self.stretch(L), 32
        r, Tc = self.solve(L, a, N)
        while True:
            r2, Tf = self.solve(L, a, 2 * N)
            diff = np.max(np.abs(Tf[::2] - Tc))
            if diff / 3 <= tol * np.max(np.abs(Tf)) or 2 * N >= 1 << 21:
                return a, 2 * N
            Tc, N = Tf, 2 * N

    def at_dem(self, L, a, N):
        r, T = self.solve(L, a, N)
        return np.interp(self.r_dem, r, T)

    def chi2(self, L, a=None, N=None):
        if a is None:
            a = self.stretch(L)
        return float(np.sum(((self.at_dem(L, a, N) - self.T_dem) * self.w) ** 2))


def fit_L_problems(probs, weighted=True, lo=1e-4, hi=1e4):
    """One L~ minimising the summed chi^2 of one or more Eq45 problems: a scan of ln L~ on
    400-cell grids, then Brent on the grids fixed at the scan's best L~; its standard error
    by Gauss-Newton (scaled by chi2_red when the points carry no errors)."""
    us = np.linspace(math.log(lo), math.log(hi), 33)
    best = min(us, key=lambda u: sum(p.chi2(math.exp(u), N=400) for p in probs))
    grids = [p.auto(math.exp(best)) for p in probs]
    tot = lambda u: sum(p.chi2(math.exp(u), a, N) for p, (a, N) in zip(probs, grids))
    du = us[1] - us[0]
    a_, b_ = max(us[0], best - du), min(us[-1], best + du)
    if not (tot(best) < tot(a_) and tot(best) < tot(b_)):
        raise NoFit("L~: no interior minimum")
    m = minimize_scalar(tot, bracket=(a_, best, b_), method="brent", tol=1e-10)
    L = math.exp(m.x)
    chi2 = tot(m.x)
    n = sum(len(p.T_dem) for p in probs)
    eps = 1e-4
    info = 0.0
    for p, (a, N) in zip(probs, grids):
        gk = (p.at_dem(L * (1 + eps), a, N) - p.at_dem(L * (1 - eps), a, N)) / (2 * eps * L) * p.w
        info += float(np.sum(gk ** 2))
    chi2_red = chi2 / (n - 1) if n > 1 else 0.0
    var = 1 / info * (1.0 if weighted else chi2_red)
    return L, math.sqrt(var), chi2_red, n


def temperature_problem(F, rows, vel):
    """fit/temperature.cpp: T_inner = the DEM T of the tip layer, the DEM T beyond it where
    `kinetic` is valid, the shear source of the velocity fit at the same level."""
    T, se, ok = F.level(rows, "T", "kinetic")
    if not (ok[F.i0] and T[F.i0] > 0):
        raise NoFit("temperature: no valid T in the tip layer")
    idx = [i for i in range(F.i0 + 1, len(F.r)) if ok[i]]
    if len(idx) < 2:
        raise NoFit("temperature: too few points")
    return Eq45(F.Ri / F.d, F.Ro / F.d, vel["c"], F.vt, T[F.i0], F.r[idx] / F.d, T[idx], se[idx]), \
        se[F.i0]


def temperature_fit(F, rows, weighted_velocity=True):
    """L~ at one level with fit's error: Gauss-Newton in T, plus the uncertainty of the
    velocity coefficients and of T_inner propagated linearly."""
    vel = velocity_row(F, rows, weighted_velocity)
    p, se_T0 = temperature_problem(F, rows, vel)
    L, se_T, chi2_red, n = fit_L_problems([p])
    th = list(vel["c"]) + [p.T0]
    sek = [math.sqrt(vel["cov"][k, k]) for k in range(3)] + [se_T0]
    gk = []
    for k in range(4):
        q = Eq45(p.Ri, p.Ro, vel["c"].copy(), p.vref, p.T0, p.r_dem, p.T_dem, 1 / p.w)
        if k < 3:
            q.c[k] = th[k] + sek[k]
        else:
            q.T0 = th[3] + sek[3]
        gk.append((fit_L_problems([q])[0] - L) / sek[k] if sek[k] > 0 else 0.0)
    var = gk[3] ** 2 * sek[3] ** 2 + float(np.array(gk[:3]) @ vel["cov"] @ np.array(gk[:3]))
    se = math.sqrt(se_T ** 2 + max(0.0, var))
    return dict(L=L, se=se, se_T=se_T, chi2_red=chi2_red, n=n, problem=p)


# ---- input -------------------------------------------------------------------------------

def speed_of(path):
    return float(os.path.basename(os.path.dirname(path))[1:])


def find_fields(results):
    if not os.path.isdir(results):
        fail(results + ": no such results folder")
    found = glob.glob(os.path.join(results, "V*", "fields.h5"))
    if not found:
        fail(results + ": no V<speed>/fields.h5")
    return sorted(found, key=speed_of)


def read_closures(path):
    """closures.tsv: {(fit, parameter): (value, stderr)}."""
    out = {}
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                continue
            c = line.rstrip("\n").split("\t")
            if len(c) >= 4:
                out[(c[0], c[1])] = (float(c[2]), float(c[3]) if c[3] else float("nan"))
    return out


# ---- output ------------------------------------------------------------------------------

def fmt(v, p=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, (int, np.integer)):
        return str(v)
    if isinstance(v, str):
        return v
    a = abs(v)
    if a != 0 and (a < 1e-3 or a >= 1e5):
        return f"{v:.{p}e}"
    return f"{v:.{p + 2}g}" if a < 1 else f"{v:.{p}f}"


class Out:
    def __init__(self, wanted):
        self.wanted = wanted

    def table(self, name, what, header, rows):
        if self.wanted and name not in self.wanted:
            return
        print(f"## {name}: {what}")
        print("\t".join(header))
        for r in rows:
            print("\t".join(fmt(x) for x in r))
        print()


def vkey(v):
    return f"{v:g}"


# ---- the three ambiguities -----------------------------------------------------------------

def levels_table(fields, out, closures):
    rows, lrows, check = [], [], []
    for reading in ("ours", "height"):
        for H in LEVELS:
            for F in fields:
                lev = F.depth_row(H) if reading == "ours" else F.height_row(H)
                if lev is None:
                    rows.append([reading, vkey(H), vkey(F.speed), "-", "-"] + ["-"] * 9
                                + ["outside the grid"])
                    continue
                z = F.z_of(lev)
                depth = F.bed / F.d - z
                row = [reading, vkey(H), vkey(F.speed), z, depth]
                note = []
                try:
                    s = stress_fit(F, lev)
                    row += [s["A"], s["A_se"], s["chi2_red"], s["n"]]
                except NoFit as e:
                    s = None
                    row += ["-"] * 4
                    note.append(str(e))
                try:
                    v = velocity_row(F, lev)
                    row += [v["slip"], v["slip_se"], v["bw"], v["bw_se"], v["n"]]
                except NoFit as e:
                    v = None
                    row += ["-"] * 5
                    note.append(str(e))
                if not note and len(lev) == 2:
                    note.append(f"rows z = {F.z[lev[0][0]] / F.d:g}, {F.z[lev[1][0]] / F.d:g} d "
                                "interpolated")
                rows.append(row + ["; ".join(n for n in note if n)])
                if reading == "ours" and closures is not None:
                    suf = f"[V={vkey(F.speed)},depth={vkey(H)}]"
                    for fit, par, val in (("stress", "A_over_Ri2", s and s["A"]),
                                          ("velocity", "slip", v and v["slip"]),
                                          ("velocity", "band_width_d", v and v["bw"])):
                        ref = closures.get((fit, par + suf))
                        if ref is None and val is None:
                            continue
                        check.append([par, vkey(F.speed), vkey(H), val if val is not None else "-",
                                      ref[0] if ref else "-",
                                      (val / ref[0] - 1) if (ref and val is not None) else "-"])
            if H == LEVELS[1]:
                for F in fields:
                    lev = F.depth_row(H) if reading == "ours" else F.height_row(H)
                    z = F.z_of(lev)
                    try:
                        t = temperature_fit(F, lev)
                        lrows.append([reading, vkey(H), vkey(F.speed), z, F.bed / F.d - z,
                                      t["L"], t["se"], t["se_T"], t["chi2_red"], t["n"]])
                    except NoFit:
                        lrows.append([reading, vkey(H), vkey(F.speed), z, F.bed / F.d - z]
                                     + ["-"] * 5)
                        t = None
                    if reading == "ours" and closures is not None and t is not None:
                        ref = closures.get(("temperature",
                                            f"L_tilde[V={vkey(F.speed)},depth={vkey(H)}]"))
                        if ref:
                            check.append(["L_tilde", vkey(F.speed), vkey(H), t["L"], ref[0],
                                          t["L"] / ref[0] - 1])
                            check.append(["L_tilde_stderr", vkey(F.speed), vkey(H), t["se"], ref[1],
                                          t["se"] / ref[1] - 1])
    out.table("H", "tau/Pm = A/r^2 (A/Ri^2, Pm = 0.6 rho_p g Hm, Hm = 25 d), slip exp(c0) and "
              "band width of the Gaussian-exponential fit at the paper's three levels; "
              "reading ours = depth H below the free surface (bin/fit), height = H above "
              "the bottom; z_d = the row's height, depth_d = bed - z",
              ["reading", "H_d", "V", "z_d", "depth_d", "A_over_Ri2", "A_se", "A_chi2_red",
               "n_stress", "slip", "slip_se", "band_width_d", "band_width_se", "n_vel", "note"],
              rows)
    out.table("H_L", "L~ of Eq. 45 (D_T = 4) at the middle level, both readings; se includes "
              "the velocity coefficients' and T_inner's uncertainty, se_T_only does not",
              ["reading", "H_d", "V", "z_d", "depth_d", "L_tilde", "se", "se_T_only",
               "chi2_red", "n"], lrows)
    if closures is not None:
        worst = max((abs(c[5]) for c in check if isinstance(c[5], float)), default=float("nan"))
        out.table("check", f"reading ours against closures.tsv of bin/fit: largest relative "
                  f"difference {worst:.2e}",
                  ["quantity", "V", "depth_d", "python", "closures_tsv", "rel_diff"], check)


def interp_at_Ri(F, rows):
    """The azimuthal mean v_theta at r = Ri, linear between the bin centres either side."""
    v, _, ok = F.level(rows, "v_theta", "density")
    i, k = F.i0 - 1, F.i0
    if i < 0 or not (ok[i] and ok[k]):
        return float("nan")
    t = (F.Ri - F.r[i]) / (F.r[k] - F.r[i])
    return ((1 - t) * v[i] + t * v[k]) / F.vt


def shifted_grid_fit(F, rows):
    """Bins centred on Ri, Ri + 2 d, ... (the first straddling the tip), emulated by the mean
    of neighbouring 2 d bins, then the Gaussian fit: exp(c0)."""
    v, se, ok = F.level(rows, "v_theta", "density")
    x, u, s = [], [], []
    for k in range(F.i0, len(F.r)):
        i = k - 1
        if not (ok[i] and ok[k]):
            continue
        m = 0.5 * (v[i] + v[k])
        if not m > 0:
            break
        x.append((0.5 * (F.r[i] + F.r[k]) - F.Ri) / (F.Ro - F.Ri))
        u.append(m / F.vt)
        s.append(0.5 * math.hypot(se[i], se[k]) / F.vt)
    p, _, _, _ = velocity_fit(np.array(x), np.array(u), np.array(s))
    return math.exp(p[0])


def slip_table(fields, fine, out, replica):
    alts = []

    def alt(key, what, fn):
        vals = []
        for F in fields + ([replica] if replica is not None else []):
            try:
                vals.append(fn(F))
            except (NoFit, KeyError):
                vals.append(float("nan"))
        alts.append((key, what, vals))

    d25 = lambda F: F.depth_row(25.0)
    alt("ours_depth20", "exp(c0) of the Gaussian fit, 2 d bins, depth 20 d (docs/results.md)",
        lambda F: velocity_row(F, F.depth_row(20.0))["slip"])
    alt("ours_depth25", "exp(c0), 2 d bins, depth 25 d (Hm: the paper's Fig. 3)",
        lambda F: velocity_row(F, d25(F))["slip"])
    alt("height25", "exp(c0), 2 d bins, 25 d above the bottom (point 1's other reading)",
        lambda F: velocity_row(F, F.height_row(25.0))["slip"])
    alt("unweighted", "exp(c0) of the Gaussian fit with equal weights on v (an ordinary "
        "least-squares curve fit, not weighted by the bins' errors), depth 25 d",
        lambda F: velocity_row(F, d25(F), weighted=False)["slip"])
    alt("unweighted_height25", "the same, 25 d above the bottom",
        lambda F: velocity_row(F, F.height_row(25.0), weighted=False)["slip"])
    alt("exponential", "exp(c0) of the pure exponential fit (c2 = 0), depth 25 d",
        lambda F: math.exp(velocity_fit(*velocity_points(F, d25(F)), form="exp")[0][0]))

    def log_fit(F):
        x, u, s = velocity_points(F, d25(F))
        X = np.vstack([np.ones_like(x), x, x * x]).T
        return math.exp(np.linalg.lstsq(X, np.log(u), rcond=None)[0][0])
    alt("semilog_unweighted", "exp(c0) of the Gaussian form fitted to ln v with equal weights "
        "(a fit on the semi-log plot), depth 25 d", log_fit)

    def band_only(F):
        x, u, s = velocity_points(F, d25(F))
        keep = u > 0.01
        return math.exp(velocity_fit(x[keep], u[keep], s[keep])[0][0])
    alt("band_bins_only", "exp(c0), only bins with v > 0.01 Omega Ri (the band), depth 25 d",
        band_only)
    alt("fit_at_first_bin", "the Gaussian fit at the first bin centre Ri + d, depth 25 d",
        lambda F: math.exp(np.polyval(velocity_row(F, d25(F))["c"][::-1],
                                      (F.r[F.i0] - F.Ri) / (F.Ro - F.Ri))))
    alt("first_bin", "v_theta of the first bin (centre Ri + d) itself, depth 25 d",
        lambda F: velocity_points(F, d25(F))[1][0])
    alt("shifted_bins", "exp(c0) on bins centred at Ri, Ri + 2 d, ... (the first straddling the "
        "tip; means of neighbouring 2 d bins), depth 25 d", lambda F: shifted_grid_fit(F, d25(F)))
    alt("at_Ri_2d", "the azimuthal mean v_theta at r = Ri itself: linear between the 2 d bins "
        "at Ri - d and Ri + d, depth 25 d", lambda F: interp_at_Ri(F, d25(F)))

    def fine_at_Ri(F):
        G = fine[F.path]
        return interp_at_Ri(G, G.depth_row(25.0))
    alt("at_Ri_1.2d", "the same between the 1.2 d bins at Ri -/+ 0.6 d (fields_bin1.2.h5)",
        fine_at_Ri)

    def fine_fit(F):
        G = fine[F.path]
        return velocity_row(G, G.depth_row(25.0))["slip"]
    alt("ours_1.2d", "exp(c0) of the Gaussian fit on 1.2 d bins (first centre Ri + 0.6 d), "
        "depth 25 d", fine_fit)

    def inside(F):
        v, _, ok = F.level(d25(F), "v_theta", "density")
        i = F.i0 - 1
        return v[i] / (F.omega * F.r[i]) if ok[i] else float("nan")
    alt("corotation_inside", "angular: v_theta/(Omega r) of the azimuthal mean in the bin just "
        "inside the tip (r = Ri - d, between the blades; 1 = rigid with the vane), depth 25 d",
        inside)
    lo, hi = PAPER_SLIP
    # the paper's Fig. 3 fits are v/V = K exp(...) with v in m/s and V dimensionless (Eq. 2):
    # at r = Ri, v/(Omega Ri) = K / (Ri sqrt(g Hm) / d), in m/s
    F0 = fields[0]
    tip = F0.Ri / F0.d * math.sqrt(F0.g * F0.Hm * F0.d)
    rows = []
    for key, what, vals in alts:
        main = vals[:len(fields)]
        fin = [x for x in main if math.isfinite(x)]
        inside_n = sum(lo - 5e-4 <= x <= hi + 5e-4 for x in fin)
        rows.append([key] + main + [min(fin) if fin else "-", max(fin) if fin else "-",
                     f"{inside_n}/{len(fin)}"] + vals[len(fields):] + [what])
    out.table("slip", f"v_theta(Ri)/(Omega Ri) by each definition, per speed; in_paper = "
              f"speeds (of the seven) within the paper's {lo}-{hi} to its rounding (0.0005); "
              f"the paper's Fig. 3 "
              f"prefactors over "
              f"Ri sqrt(g Hm)/d = {tip:.3f} m/s: 8.407 -> {8.407 / tip:.3f}, "
              f"9.1614 -> {9.1614 / tip:.3f}; V=0.04_previous: the previous campaign's "
              f"run of V = 0.04, another pack (its 1.2 d bins not read)",
              ["alternative"] + [f"V={vkey(F.speed)}" for F in fields] +
              ["min", "max", "in_paper"] + (["V=0.04_previous"] if replica is not None else [])
              + ["definition"], rows)
    frows = [["paper_dash", "-", "Fig. 3", 8.407 / tip, -7.406, -21.02,
              band_x(-7.406, -21.02) * 30, "v/V = 8.407 exp(-7.406 x - 21.02 x^2)"],
             ["paper_solid", "-", "Fig. 3", 9.1614 / tip, -9.054, -38.6,
              band_x(-9.054, -38.6) * 30, "v/V = 9.1614 exp(-9.054 x - 38.6 x^2)"]]
    for F in fields:
        for key, w in (("ours", True), ("unweighted", False)):
            v = velocity_row(F, d25(F), w)
            frows.append([key, vkey(F.speed), "depth 25 d", v["slip"], v["c"][1], v["c"][2],
                          v["bw"],
                          f"{v['n']} bins"])
    # the paper's two lines against our bins at the same radii (depth 25 d)
    slow, fast = fields[0], fields[-1]
    vs, _, _ = slow.level(d25(slow), "v_theta", "density")
    vf, _, _ = fast.level(d25(fast), "v_theta", "density")
    prow = []
    for i in range(fast.i0, fast.i0 + 6):
        x = (fast.r[i] - fast.Ri) / (fast.Ro - fast.Ri)
        prow.append([fast.r[i] / fast.d, x, 8.407 / tip * math.exp(-7.406 * x - 21.02 * x * x),
                     vf[i] / fast.vt, 9.1614 / tip * math.exp(-9.054 * x - 38.6 * x * x),
                     vs[i] / slow.vt])
    out.table("slip_profile", f"v_theta/(Omega Ri) at our bin centres (depth 25 d): the paper's "
              f"Fig. 3 lines against our V = {vkey(fast.speed)} and V = {vkey(slow.speed)} bins",
              ["r_d", "x", "paper_dash", f"ours_V={vkey(fast.speed)}", "paper_solid",
               f"ours_V={vkey(slow.speed)}"], prow)
    out.table("slip_fit", "the Gaussian-exponential fits exp(c0 + c1 x + c2 x^2), x = (r - Ri)/"
              "(Ro - Ri): the paper's two lines of Fig. 3 (Hm = 25 d, speeds not named; slip = "
              "prefactor over Ri sqrt(g Hm)/d) against ours, weighted and unweighted",
              ["fit", "V", "level", "slip", "c1", "c2", "band_width_d", "what"], frows)


def L_tables(fields, out, replica):
    per = []
    for F in fields:
        t = temperature_fit(F, F.depth_row(F.Hm))
        t["V"] = F.speed
        t["L_unw"] = temperature_fit(F, F.depth_row(F.Hm), weighted_velocity=False)["L"]
        per.append(t)
    out.table("L_speeds", "L~ per speed at depth Hm = 25 d (bin/fit's); se_scaled = se "
              "sqrt(chi2_red), the error if the misfit of Eq. 45 to T(r) is scatter; "
              "T_inner = the tip layer's T (m^2/s^2); L_unweighted_vel = L~ with the shear "
              "source of the unweighted velocity fit (table slip)",
              ["V", "L_tilde", "se", "se_T_only", "chi2_red", "se_scaled", "n", "T_inner",
               "L_unweighted_vel"],
              [[vkey(t["V"]), t["L"], t["se"], t["se_T"], t["chi2_red"],
                t["se"] * math.sqrt(t["chi2_red"]), t["n"], t["problem"].T0, t["L_unw"]]
               for t in per])

    def ivw(sub, scaled=False):
        L = np.array([t["L"] for t in sub])
        se = np.array([t["se"] * (math.sqrt(t["chi2_red"]) if scaled else 1) for t in sub])
        w = 1 / se ** 2
        m = float(np.sum(w * L) / np.sum(w))
        chi2 = float(np.sum(((L - m) / se) ** 2))
        dof = len(L) - 1
        chi2_red = chi2 / dof if dof > 0 else 0.0
        e = 1 / math.sqrt(np.sum(w)) * (math.sqrt(chi2_red) if chi2_red > 1 else 1)
        return m, e, chi2_red, len(L)

    rows = []

    def add(method, what, m, e, chi2_red, n):
        rows.append([method, m, e, chi2_red, n, (m - PAPER_L) / e, what])

    add("ivw_all", "inverse-variance mean of the seven per-speed L~ (bin/fit's /temperature); "
        "se scaled by sqrt(chi2_red) of the mean", *ivw(per))
    add("ivw_scaled_errors", "the same with each speed's se scaled by sqrt(its chi2_red)",
        *ivw(per, True))
    add("mean_unweighted", "plain mean of the seven, se = sd/sqrt(7)",
        float(np.mean([t["L"] for t in per])),
        float(np.std([t["L"] for t in per], ddof=1) / math.sqrt(len(per))), float("nan"), len(per))
    probs = [t["problem"] for t in per]
    L, e, c, n = fit_L_problems(probs)
    add("joint_err_weighted", "one L~ fitted to every speed's T(r) points at once, weights "
        "1/se_T^2 (T-only error)", L, e, c, n)
    abs_probs = [Eq45(p.Ri, p.Ro, p.c, p.vref, p.T0, p.r_dem, p.T_dem, None) for p in probs]
    L, e, c, n = fit_L_problems(abs_probs, weighted=False)
    c = float("nan")  # in (m^2/s^2)^2: no scale
    add("joint_weighted_by_T", "one L~ fitted to every speed's T(r) with equal weights in T "
        "(m^2/s^2): the points of large T, the fast speeds, dominate (se scaled by chi2_red)",
        L, e, c, n)
    rel_probs = [Eq45(p.Ri, p.Ro, p.c, p.vref, p.T0, p.r_dem, p.T_dem, p.T_dem) for p in probs]
    L, e, c, n = fit_L_problems(rel_probs, weighted=False)
    add("joint_relative", "one L~ fitted to every speed's T(r) in relative residuals "
        "(T_model/T_dem - 1, as on the semi-log inset of Fig. 11; se scaled by chi2_red)",
        L, e, c, n)
    fast = [t for t in per if t["V"] >= 0.02]
    add("ivw_fast", "inverse-variance mean of V = 0.02 and 0.04", *ivw(fast))
    add("V0.04_only", "the fastest speed alone", per[-1]["L"], per[-1]["se"], per[-1]["chi2_red"],
        1)
    out.table("L_combined", f"one L~ over several speeds; z_paper = (L - {PAPER_L})/se",
              ["method", "L_tilde", "se", "chi2_red", "n", "z_paper", "what"], rows)

    # trend in log10 V, and the replica of V = 0.04
    V = np.log10([t["V"] for t in per])
    L = np.array([t["L"] for t in per])
    raw = np.array([t["se"] for t in per])
    trows = []

    def slope(key, se, what):
        X = np.vstack([np.ones_like(V), V]).T / se[:, None]
        beta, *_ = np.linalg.lstsq(X, L / se, rcond=None)
        cov = np.linalg.inv(X.T @ X)
        res = (L - (beta[0] + beta[1] * V)) / se
        chi2_red = float(np.sum(res ** 2)) / (len(L) - 2)
        trows.append([key, beta[1], math.sqrt(cov[1, 1]), beta[1] / math.sqrt(cov[1, 1]),
                      chi2_red, what])
        return chi2_red

    c_line = slope("slope_raw_errors", raw, "dL~/dlog10(V) of a weighted line, the per-speed se "
                   "as given; z = slope/se")
    slope("slope_line_scatter", raw * math.sqrt(c_line), "the same, errors scaled by the line's "
          "own sqrt(chi2_red) (the scatter of the speeds about the trend)")
    slope("slope_eq45_misfit", np.array([t["se"] * math.sqrt(t["chi2_red"]) for t in per]),
          "the same, each se scaled by sqrt(chi2_red) of its Eq. 45 fit")
    trows.append(["rise_0.0005_minus_0.04", per[0]["L"] - per[-1]["L"],
                  math.hypot(per[0]["se"], per[-1]["se"]),
                  (per[0]["L"] - per[-1]["L"]) / math.hypot(per[0]["se"], per[-1]["se"]),
                  float("nan"), "slowest minus fastest, raw se"])
    if replica is not None:
        a = per[-1]
        b = temperature_fit(replica, replica.depth_row(replica.Hm))
        diff = b["L"] - a["L"]
        s_run = abs(diff) / math.sqrt(2)
        trows.append(["V0.04_main", a["L"], a["se"], float("nan"), a["chi2_red"],
                      f"{a['problem'].r_dem.size} points, window {fields[-1].window:.3f} s"])
        trows.append(["V0.04_previous", b["L"], b["se"], float("nan"), b["chi2_red"],
                      f"the previous campaign's run: another pack, window {replica.window:.3f} s"])
        trows.append(["V0.04_difference", diff, math.hypot(a["se"], b["se"]),
                      diff / math.hypot(a["se"], b["se"]), float("nan"),
                      "previous - main; z over the combined se"])
        sc = math.hypot(a["se"] * math.sqrt(a["chi2_red"]), b["se"] * math.sqrt(b["chi2_red"]))
        trows.append(["V0.04_difference_scaled", diff, sc, diff / sc, float("nan"),
                      "the same over the chi2_red-scaled errors"])
        trows.append(["run_scatter", s_run, float("nan"), float("nan"), float("nan"),
                      "one run's scatter estimated from the pair, |difference|/sqrt(2) (one "
                      "degree of freedom)"])
        slope("slope_replica_scatter", np.hypot(raw, s_run), "the line again, each se combined "
              "with that run scatter")
        rise = per[0]["L"] - per[-1]["L"]
        e = math.sqrt(per[0]["se"] ** 2 + per[-1]["se"] ** 2 + 2 * s_run ** 2)
        trows.append(["rise_replica_scatter", rise, e, rise / e, float("nan"),
                      "slowest minus fastest, se combined with the run scatter"])
    out.table("L_trend", "is the rise of L~ with falling V beyond the errors?",
              ["row", "value", "se", "z", "chi2_red", "what"], trows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True, help="the committed results folder")
    ap.add_argument("--table", nargs="*", default=[],
                    help="print only these tables (H H_L check slip slip_profile slip_fit L_speeds "
                    "L_combined L_trend)")
    a = ap.parse_args()
    paths = find_fields(a.results)
    fields = [Fields(p) for p in paths]
    fine = {}
    for F in fields:
        p = os.path.join(os.path.dirname(F.path), "fields_bin1.2.h5")
        if os.path.exists(p):
            fine[F.path] = Fields(p)
    rep = os.path.join(a.results, "previous", "V0.04", "fields.h5")
    replica = Fields(rep) if os.path.exists(rep) else None
    ct = os.path.join(a.results, "closures.tsv")
    closures = read_closures(ct) if os.path.exists(ct) else None
    print(f"# paper_choices: {a.results}: {len(fields)} speeds "
          f"{', '.join(vkey(F.speed) for F in fields)}; bed "
          f"{min(F.bed / F.d for F in fields):.2f}-{max(F.bed / F.d for F in fields):.2f} d; "
          f"closures.tsv {'read' if closures else 'absent'}; replica "
          f"{'previous/V0.04' if replica else 'absent'}")
    print()
    out = Out(set(a.table))
    try:
        levels_table(fields, out, closures)
        slip_table(fields, fine, out, replica)
        L_tables(fields, out, replica)
    except NoFit as e:
        fail(str(e))


if __name__ == "__main__":
    main()
