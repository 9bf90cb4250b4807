#!/usr/bin/python3
"""Asserts that every dataset of the given HDF5 files carries a non-empty `units` and a
one-line `description` attribute (docs/DESIGN.md "Self-describing outputs").
Prints one line per offending dataset and exits 1 if there is any; prints the count checked."""
import sys

import h5py

bad, n = [], 0
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            global n
            if not isinstance(obj, h5py.Dataset):
                return
            n += 1
            u, d = obj.attrs.get("units"), obj.attrs.get("description")
            if isinstance(u, bytes):
                u = u.decode()
            if isinstance(d, bytes):
                d = d.decode()
            if not isinstance(u, str) or not u:
                bad.append(f"{path}: /{name}: no units")
            if not isinstance(d, str) or not d or "\n" in d:
                bad.append(f"{path}: /{name}: no one-line description")
        f.visititems(visit)
for b in bad:
    print(b)
print(f"checked {n} datasets in {len(sys.argv) - 1} files, {len(bad)} problems")
sys.exit(1 if bad else 0)
