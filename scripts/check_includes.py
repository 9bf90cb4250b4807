#!/usr/bin/env python3
"""Whether simulate's includes flow one way (docs/DESIGN.md §5 "Where a change goes"): a file
of a folder includes headers of its own folder and of the folders before it in ORDER only, and
every folder of simulate/ is in ORDER. Prints each include that runs back and exits 1."""
import os, re, sys

ORDER = ["contact", "engine", "parallel", "run", "cell", "stages"]
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "simulate")
bad = []
for folder in sorted(os.listdir(root)):
    path = os.path.join(root, folder)
    if not os.path.isdir(path) or folder == "bench":
        continue
    if folder not in ORDER:
        bad.append(f"simulate/{folder}/: a folder not in the include order of {__file__}")
        continue
    for name in sorted(os.listdir(path)):
        if not name.endswith((".cpp", ".hpp")):
            continue
        text = open(os.path.join(path, name)).read()
        for m in re.finditer(r'#include "(?:simulate/)?([a-z_]+)/[a-z_]+\.hpp"', text):
            to = m.group(1)
            if to in ORDER and ORDER.index(to) > ORDER.index(folder):
                bad.append(f"simulate/{folder}/{name} includes {to}/, which comes after {folder}/")
        for m in re.finditer(r'#include "([a-z_]+\.hpp)"', text):
            if not os.path.exists(os.path.join(root, "..", "common", m.group(1))):
                bad.append(f"simulate/{folder}/{name}: include \"{m.group(1)}\" names no path from the root")
for b in bad:
    print("check-includes:", b, file=sys.stderr)
sys.exit(1 if bad else 0)
