#!/usr/bin/env python3
"""Prints one key of a scene file, for the Makefile: `scene_get.py data/scenes/small.toml
pipeline.speeds` -> `0.02 0.04 0.08`. A list prints space-separated, a number as Python's
shortest repr (so 5e-4 prints 0.0005: that string names the pipeline's V<speed> folders).
A missing file or key prints nothing on stdout, one line on stderr, and exits 1.

(simulate has no `scene --get` command yet; this reads the same TOML the tools read.)
"""
import sys
import tomllib


def text(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return " ".join(text(x) for x in v)
    return repr(v) if isinstance(v, float) else str(v)


def main(argv):
    if len(argv) != 3:
        print("usage: scene_get.py SCENE.toml SECTION.KEY", file=sys.stderr)
        return 2
    path, key = argv[1], argv[2]
    try:
        with open(path, "rb") as f:
            v = tomllib.load(f)
        for part in key.split("."):
            v = v[part]
    except (OSError, tomllib.TOMLDecodeError) as e:
        print(f"scene_get: {path}: {e}", file=sys.stderr)
        return 1
    except (KeyError, TypeError):
        print(f"scene_get: {path}: no key '{key}'", file=sys.stderr)
        return 1
    print(text(v))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
