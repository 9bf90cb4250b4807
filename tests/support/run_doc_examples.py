#!/usr/bin/python3
"""Runs the Python examples of docs/reading-outputs.md on real files.

    run_doc_examples.py DOC kind=FILE ...      (kinds: samples fields closures profile; any
                                                runs on every file given)
Each ```python block starts with '# reads: <kind>'; it runs with its file as sys.argv[1].
Exits 1 if a block fails or a kind given has no example."""
import re
import subprocess
import sys

doc = open(sys.argv[1]).read()
files = dict(a.split("=", 1) for a in sys.argv[2:])
blocks = re.findall(r"```python\n(.*?)```", doc, re.S)
ran, failed, kinds = 0, 0, set()
for b in blocks:
    m = re.match(r"# reads: (\w+)", b)
    if not m:
        print("example without '# reads:'", b[:60])
        failed += 1
        continue
    kind = m.group(1)
    kinds.add(kind)
    targets = list(files.values()) if kind == "any" else ([files[kind]] if kind in files else [])
    for t in targets:
        p = subprocess.run([sys.executable, "-c", b, t], capture_output=True, text=True)
        ran += 1
        if p.returncode != 0:
            failed += 1
            print(f"example '{kind}' on {t} failed:\n{p.stderr}")
missing = [k for k in files if k not in kinds]
for k in missing:
    print("no example reads", k)
print(f"ran {ran} examples, {failed} failed")
sys.exit(1 if failed or missing else 0)
