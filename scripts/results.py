#!/usr/bin/python3
"""Committed results of a long study (data/results/<scene>/): what a finished speed keeps, and the
check that `make figures RESULTS=...` runs before it fits and draws anything.

  results.py keep  --samples S --fields F [--fields-bin F12] --log L --out DIR
      DIR/fields.h5 (and fields_bin1.2.h5), DIR/run.h5 (the run's monitor and root attributes,
      no particle data) and DIR/run.log; the run's wall time and writer go into the attributes of
      fields.h5 (run_wall_seconds, run_writer). Every file is written as .tmp, then renamed.
  results.py check --results DIR --scene SCENE.toml --simulate BIN [--speeds V ...]
                   [--set section.key=value ...]
      every DIR/V<speed>/fields.h5 exists, has the current fields schema, and was made from the
      scene file of the repository (every section but [pipeline] equal, key by key, as the
      simulate binary resolves it; with --set, as it resolves the scene with those keys
      overridden: a variant such as Fig. B.1's stiffer material). Prints the speeds found
      (with --speeds: checks those).
      A failure is one line naming the file, exit status 1.
  results.py speeds --results DIR --scene SCENE.toml --simulate BIN --out MK
      the check of DIR; writes the make fragment MK: RESULT_SPEEDS (ascending).
  results.py closures --results DIR --scene SCENE.toml --simulate BIN --fit BIN --solve-profile BIN
                      [--set section.key=value ...] [--strain S]
      fits the checked set (DIR/V<speed>/, ascending speed) with `fit
      --skip-failed` into DIR/closures.h5, closures.tsv and fit.log (its /inputs dataset names
      the fields files, relative to the working folder), then solves Eq. 45 for every
      speed into V<speed>/profile.h5 beside its fields: what `make figures RESULTS=DIR` makes,
      kept so that the closures of a committed study can be read without running anything.
  results.py table --results DIR
      a Markdown table of the kept runs: speed, steps, wall time, rate, steady state, window,
      tip shear rate, bed height (the record of each speed in docs/results.md).
"""
import argparse
import os
import shutil
import subprocess
import tempfile
import sys

import h5py
import numpy as np

FIELDS_SCHEMA = "vanecell.fields/2"
IGNORED_SECTIONS = {"pipeline"}  # which speeds a Makefile runs is not part of the experiment


def fail(msg):
    print("results: error: " + msg, file=sys.stderr)
    sys.exit(1)


def text(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.size == 1:
        return text(v.reshape(-1)[0])
    return str(v)


def strip_comment(line):
    quoted = False
    for i, ch in enumerate(line):
        if ch == '"':
            quoted = not quoted
        elif ch == "#" and not quoted:
            return line[:i]
    return line


def parse_toml(t):
    """The resolved scene as {section: {key: value text}} (our own TOML: one key per line,
    comments after '#', no nested tables); enough to compare two resolved scenes key by key."""
    out, sec = {}, None
    for line in t.splitlines():
        line = strip_comment(line).strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            sec = line[1:-1].strip()
            out.setdefault(sec, {})
        elif "=" in line and sec is not None:
            k, v = line.split("=", 1)
            out[sec][k.strip()] = v.strip()
    return out


def copy_atomic(src, dst):
    tmp = dst + ".tmp"
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def keep(a):
    os.makedirs(a.out, exist_ok=True)
    with h5py.File(a.samples, "r") as s:
        attrs = {k: s.attrs[k] for k in s.attrs}
        tmp = os.path.join(a.out, "run.h5.tmp")
        with h5py.File(tmp, "w") as r:
            for k, v in attrs.items():
                r.attrs[k] = v
            r.attrs["description"] = ("the run's root attributes and monitor, kept from " +
                                      os.path.basename(a.samples) + " without its particle data")
            if "monitor" in s:
                s.copy(s["monitor"], r, "monitor")
            if "walls" in s:
                s.copy(s["walls"], r, "walls")
        os.replace(tmp, os.path.join(a.out, "run.h5"))
    for src, name in ((a.fields, "fields.h5"), (a.fields_bin, "fields_bin1.2.h5")):
        if not src:
            continue
        tmp = os.path.join(a.out, name + ".tmp")
        shutil.copyfile(src, tmp)
        with h5py.File(tmp, "a") as f:
            f.attrs["run_wall_seconds"] = float(text(attrs.get("wall_seconds", "nan")))
            f.attrs["run_writer"] = text(attrs.get("writer", "unknown"))
        os.replace(tmp, os.path.join(a.out, name))
    if a.log:
        copy_atomic(a.log, os.path.join(a.out, "run.log"))
    print("results: kept %s (run wall time %.0f s)" % (a.out, float(text(attrs.get("wall_seconds", "nan")))))


def resolve_scene(simulate, toml_text, path):
    """A file's stored scene resolved by today's simulate: a key added since the file was
    written takes its default (an added key's default keeps the behaviour before it)."""
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as t:
        t.write(toml_text)
    try:
        return subprocess.run([simulate, "scene", "--scene", t.name], check=True,
                              capture_output=True, text=True).stdout
    except subprocess.CalledProcessError as e:
        fail(path + ": its scene cannot be read (" + (e.stderr.strip().splitlines() or ["?"])[-1] + ")")
    finally:
        os.remove(t.name)


def check_folder(results, scene, simulate, sets=None, speeds=None, strain=None):
    """The speeds of the results in folder `results` (or those named), every one checked; a
    failure ends the script with one line naming the file."""
    if not os.path.isdir(results):
        fail(results + ": no such folder of results")
    try:
        over = []
        for kv in sets or []:
            if "=" not in kv:
                fail("--set " + kv + ": expected section.key=value")
            k, v = kv.split("=", 1)
            over += ["--" + k, v]
        resolved = subprocess.run([simulate, "scene", "--scene", scene] + over, check=True,
                                  capture_output=True, text=True).stdout
    except subprocess.CalledProcessError as e:
        fail(scene + ": " + e.stderr.strip().splitlines()[-1] if e.stderr else scene)
    want = {k: v for k, v in parse_toml(resolved).items() if k not in IGNORED_SECTIONS}
    if speeds:
        speeds = list(speeds)
    else:
        speeds = sorted((d[1:] for d in os.listdir(results)
                         if d.startswith("V") and os.path.isdir(os.path.join(results, d))),
                        key=float)
    if not speeds:
        fail(results + ": no results (no V<speed>/fields.h5 in it)")
    for v in speeds:
        path = os.path.join(results, "V" + v, "fields.h5")
        if not os.path.isfile(path):
            fail(path + ": no such file (results of speed " + v + " missing)")
        try:
            with h5py.File(path, "r") as f:
                schema = text(f.attrs.get("schema", ""))
                got_scene = text(f.attrs.get("scene", ""))
                writer = text(f.attrs.get("writer", ""))
        except OSError as e:
            fail(path + ": not a readable HDF5 file (" + str(e).split("(")[0].strip() + ")")
        if schema != FIELDS_SCHEMA:
            fail(path + ": fields schema '" + schema + "', this version reads " + FIELDS_SCHEMA +
                 " (average the run again)")
        if not writer:
            fail(path + ": no writer attribute (not written by average)")
        got = {k: v for k, v in parse_toml(resolve_scene(simulate, got_scene, path)).items()
               if k not in IGNORED_SECTIONS}
        for sec in sorted(set(want) | set(got)):
            for key in sorted(set(want.get(sec, {})) | set(got.get(sec, {}))):
                w, g = want.get(sec, {}).get(key), got.get(sec, {}).get(key)
                if w != g:
                    fail(path + ": results of another scene: " + sec + "." + key + " = " +
                         str(g) + " there, " + str(w) + " in " + scene)
        if strain is not None:
            run = os.path.join(results, "V" + v, "run.h5")
            try:
                with h5py.File(run, "r") as f:
                    got_strain = float(text(f.attrs.get("strain_requested", "nan")))
            except OSError:
                fail(run + ": no such file or not HDF5 (the run's attributes are needed)")
            if not got_strain == strain:
                fail(run + ": sampled over a strain of " + str(got_strain) + ", expected " +
                     str(strain))
    return speeds


def check(a):
    print(" ".join(check_folder(a.results, a.scene, a.simulate, a.set, a.speeds, a.strain)))


def write_text_atomic(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def speeds(a):
    found = check_folder(a.results, a.scene, a.simulate)
    write_text_atomic(a.out, "RESULT_SPEEDS := " + " ".join(found) + "\n")


def closures(a):
    """The set's closures and profiles, written into the results folder itself."""
    dirs = [os.path.join(a.results, "V" + v)
            for v in check_folder(a.results, a.scene, a.simulate, a.set, strain=a.strain)]
    fields = [os.path.join(d, "fields.h5") for d in dirs]
    out = os.path.join(a.results, "closures.h5")
    tsv = os.path.join(a.results, "closures.tsv")
    log = os.path.join(a.results, "fit.log")
    # (fit names its inputs in closures.h5 /inputs, as given: relative to the working folder)
    with open(log + ".tmp", "w") as lf:
        r = subprocess.run([a.fit, "--skip-failed", "--fields"] + fields +
                           ["--out", out, "--tsv", tsv], stderr=lf)
    os.replace(log + ".tmp", log)
    if r.returncode != 0:
        fail(out + ": fit failed (" + log + ")")
    for d in dirs:
        r = subprocess.run([a.solve_profile, "--fields", os.path.join(d, "fields.h5"),
                            "--closures", out, "--out", os.path.join(d, "profile.h5")],
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail(os.path.join(d, "profile.h5") + ": " + (r.stderr.strip().splitlines() or ["solve_profile failed"])[-1])
    print("results: closures of %d speeds in %s, profiles beside their fields" % (len(dirs), out))


def table(a):
    rows = []
    for d in os.listdir(a.results):
        path = os.path.join(a.results, d, "run.h5")
        if d.startswith("V") and os.path.isfile(path):
            with h5py.File(path, "r") as f:
                g = lambda k: float(text(f.attrs[k]))
                rows.append((g("speed"), int(g("steps")), g("wall_seconds"), g("particle_steps_per_second"),
                             int(text(f.attrs["steady_reached"])), g("steady_time"), g("sample_window"),
                             g("gamma_dot_estimate"), g("bed_height") / g("d_mean"), int(g("threads")),
                             text(f.attrs["writer"])))
    print("| V | steps | wall / s | particle-steps/s | steady | spin-up / s | window / s | tip shear rate / s-1 | bed / d | threads | writer |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sorted(rows, reverse=True):
        print("| %g | %d | %.0f | %.3g | %s | %.3g | %.3g | %.3g | %.2f | %d | %s |" %
              (r[0], r[1], r[2], r[3], "yes" if r[4] else "no", r[5], r[6], r[7], r[8], r[9], r[10]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    k = sub.add_parser("keep")
    k.add_argument("--samples", required=True)
    k.add_argument("--fields", required=True)
    k.add_argument("--fields-bin")
    k.add_argument("--log")
    k.add_argument("--out", required=True)
    def runs_of(name):  # a subcommand that reads a results folder of a scene's runs
        q = sub.add_parser(name)
        q.add_argument("--results", required=True)
        q.add_argument("--scene", required=True)
        q.add_argument("--simulate", default="bin/simulate")
        return q
    c = runs_of("check")
    c.add_argument("--speeds", nargs="*")
    c.add_argument("--set", nargs="*", help="section.key=value overrides of a variant")
    c.add_argument("--strain", type=float,
                   help="the tip strain the runs were sampled over (run.h5 strain_requested)")
    m = runs_of("speeds")
    m.add_argument("--out", required=True)
    cl = runs_of("closures")
    cl.add_argument("--fit", default="bin/fit")
    cl.add_argument("--solve-profile", default="bin/solve_profile")
    cl.add_argument("--set", nargs="*", help="section.key=value overrides of the set's runs")
    cl.add_argument("--strain", type=float,
                    help="the tip strain the runs were sampled over (run.h5 strain_requested)")
    t = sub.add_parser("table")
    t.add_argument("--results", required=True)
    a = p.parse_args()
    {"keep": keep, "check": check, "speeds": speeds, "closures": closures, "table": table}[a.cmd](a)


if __name__ == "__main__":
    main()
