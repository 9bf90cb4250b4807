#!/usr/bin/python3
"""Writes the snapshots of a samples file (vanecell.samples/1) as LIGGGHTS text dumps, so
that `simulate import` can be tested on exactly the state `simulate` wrote.

    samples_to_dump.py SAMPLES.h5 OUTDIR [--pairs-h5 PAIRS.h5] [--format liggghts|lammps]

OUTDIR/dump.<step>.txt   dump custom, the columns in the shuffled order of
                         tests/data/liggghts_box/in.box, every value as %.17g (round trip)
OUTDIR/pairs.<step>.txt  the particle-particle contacts as a dump local of LIGGGHTS
                         `compute pair/gran/local pos id force` (12 columns), or of LAMMPS
                         property/local patom1 patom2 + pair/local fx fy fz (--format lammps)
--pairs-h5               a copy of SAMPLES.h5 with the wall contacts removed (what an import
                         of pair contacts can reproduce), for the reference average
Ids are rows + 1 (LIGGGHTS counts from 1); step = round(time / dt).
"""
import argparse
import os

import h5py
import numpy as np


def g(v):
    return repr(float(v))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("samples")
    p.add_argument("outdir")
    p.add_argument("--pairs-h5", default="")
    p.add_argument("--format", default="liggghts")
    a = p.parse_args()
    os.makedirs(a.outdir, exist_ok=True)
    with h5py.File(a.samples, "r") as f:
        dt = float(f.attrs["dt"])
        rad = f["/particles/radius"][()]
        t = f["/snapshots/time"][()]
        pos, vel, ang = f["/snapshots/position"], f["/snapshots/velocity"], f["/snapshots/angular_velocity"]
        off = f["/contacts/offset"][()]
        ci, cj = f["/contacts/i"][()], f["/contacts/j"][()]
        cf = f["/contacts/force"][()]
        scene = f.attrs["scene"]
        n = len(rad)
        # box bounds: the scene's walls for kind box, else the particles' extent
        lo, hi = pos[()].reshape(-1, 3).min(0) - rad.max(), pos[()].reshape(-1, 3).max(0) + rad.max()
        if isinstance(scene, bytes):
            scene = scene.decode()
        if 'kind = "box"' in scene:
            import tomllib
            sc = tomllib.loads(scene)
            d = sc["particles"]["d_mean"]
            lo, hi = np.zeros(3), np.array(sc["geometry"]["box"]) * d
        for s in range(len(t)):
            step = int(round(t[s] / dt))
            P, V, W = pos[s], vel[s], ang[s]
            with open(os.path.join(a.outdir, f"dump.{step}.txt"), "w") as o:
                o.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n")
                for c in range(3):
                    o.write(f"{g(lo[c])} {g(hi[c])}\n")
                o.write("ITEM: ATOMS vz radius id x omegaz type vy y omegax z vx omegay \n")
                for i in range(n):
                    o.write(" ".join([g(V[i, 2]), g(rad[i]), str(i + 1), g(P[i, 0]), g(W[i, 2]), "1", g(V[i, 1]),
                                      g(P[i, 1]), g(W[i, 0]), g(P[i, 2]), g(V[i, 0]), g(W[i, 1])]) + " \n")
            rows = [k for k in range(off[s], off[s + 1]) if cj[k] >= 0]
            with open(os.path.join(a.outdir, f"pairs.{step}.txt"), "w") as o:
                o.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{len(rows)}\nITEM: BOX BOUNDS ff ff ff\n")
                for c in range(3):
                    o.write(f"{g(lo[c])} {g(hi[c])}\n")
                if a.format == "lammps":
                    o.write("ITEM: ENTRIES c_pp[1] c_pp[2] c_pf[1] c_pf[2] c_pf[3] \n")
                else:
                    o.write("ITEM: ENTRIES " + " ".join(f"c_pgl[{k}]" for k in range(1, 13)) + " \n")
                for k in rows:
                    i, j = ci[k], cj[k]
                    if a.format == "lammps":
                        vals = [str(i + 1), str(j + 1)] + [g(x) for x in cf[k]]
                    else:
                        vals = [g(x) for x in P[i]] + [g(x) for x in P[j]] + [str(i + 1), str(j + 1), "0"] + [g(x) for x in cf[k]]
                    o.write(" ".join(vals) + " \n")
    if a.pairs_h5:
        with h5py.File(a.samples, "r") as f, h5py.File(a.pairs_h5, "w") as o:
            for k, v in f.attrs.items():
                o.attrs[k] = v
            def copy(name, obj):
                if isinstance(obj, h5py.Dataset) and not name.startswith("contacts/"):
                    f.copy(obj, o, name=name)
            f.visititems(copy)
            keep = cj >= 0
            seg = np.concatenate([[0], np.cumsum([keep[off[s]:off[s + 1]].sum() for s in range(len(off) - 1)])])
            o["/contacts/offset"] = seg.astype(np.uint64)
            for name in ("i", "j", "force", "branch", "point"):
                o["/contacts/" + name] = f["/contacts/" + name][()][keep]


if __name__ == "__main__":
    main()
