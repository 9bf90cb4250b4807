#!/usr/bin/python3
"""Whether a chute's flow is steady over its averaging window.

  chute_steady.py SAMPLES FIRST

SAMPLES: a chute's particle file; FIRST: the first snapshot averaged. Prints one line: the
flowing grains' mean speed down the slope in the two halves of the window, and the
acceleration between them as a fraction of g sin(theta), the weight that drives the layer
(above 1 %, its inertia enters the force balance sigma_xz / sigma_zz = tan(theta)); exit
status 0 if it is below 1 %, 2 if not, 1 on an error (one line `chute_steady: error: ...`).
"""
import re
import sys

import h5py
import numpy as np


def main():
    if len(sys.argv) != 3:
        print("chute_steady: error: usage: chute_steady.py SAMPLES FIRST", file=sys.stderr)
        return 1
    try:
        with h5py.File(sys.argv[1], "r") as f:
            nb = int(f.attrs["fixed_particles"])
            scene = f.attrs["scene"]
            scene = scene.decode() if isinstance(scene, bytes) else scene
            t = f["snapshots/time"][...]
            vx = f["snapshots/velocity"][:, nb:, 0]
            g = float(f.attrs["gravity"])
    except (OSError, KeyError) as e:
        print("chute_steady: error: %s: %s" % (sys.argv[1], e), file=sys.stderr)
        return 1
    m = re.search(r"^angle\s*=\s*([-+0-9.eE]+)", scene, re.M)
    first = int(sys.argv[2])
    if m is None or not 0 <= first < len(t) - 3:
        print("chute_steady: error: %s: no chute.angle, or FIRST beyond the snapshots" % sys.argv[1],
              file=sys.stderr)
        return 1
    theta = np.radians(float(m.group(1)))
    mid = (first + len(t)) // 2
    v1, v2 = vx[first:mid].mean(), vx[mid:].mean()
    dt = t[first:mid].mean() - t[mid:].mean()
    ratio = abs(v2 - v1) / abs(dt) / (g * np.sin(theta))
    print("mean speed %.4g then %.4g m/s: acceleration %.3g of g sin(theta)%s" %
          (v1, v2, ratio, "" if ratio < 0.01 else " (not steady)"))
    return 0 if ratio < 0.01 else 2


if __name__ == "__main__":
    sys.exit(main())
