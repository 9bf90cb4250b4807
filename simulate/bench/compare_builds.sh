#!/usr/bin/env bash
# This build of the engine against a previous build and LIGGGHTS, side by side on one idle
# machine (the measurements: docs/performance.md): the pour bench, box10k and the sheared small
# vane wedge alternately with the previous engine (best of 3), hooke and frictionless variants,
# then the LIGGGHTS peer.
# QUICK=1: only box10k and the sheared small wedge, alternately, and the LIGGGHTS peer (the
# side-by-side check of a change that must keep the speed; ~5 min).
# usage: BASE=/path/to/previous/bin/simulate SHEARED=sheared.h5 [PAPER_PACK=pack.h5] [QUICK=1]
#        [ORIGIN=/path/to/e9a791c/bin/simulate ORIGIN_SCENE=its/small.toml ORIGIN_SHEARED=f.h5]
#        simulate/bench/compare_builds.sh
#   SHEARED: a particle file of the small scene sheared at V = 0.02, written by the previous
#   build (bin/simulate run --scene data/scenes/small.toml --init pack.h5 --speed 0.02
#   --steps 60000 --sample-every 60000), so that both builds can read it.
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
B=$root/../shared/bench; SC=$root/data/scenes/small.toml
BASE=${BASE:?set BASE to the bin/simulate of the previous build}; SHEARED=${SHEARED:?set SHEARED}
echo "# builds compared $(date -u +%FT%TZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
# the pour bench (rate and peak memory per particle) for this build, then for the previous one
cd "$root"
if [ -z "${QUICK:-}" ]; then
NO_PEER=1 OMP_WAIT_POLICY=active simulate/bench/bench.sh "2500 10000 40000 160000" 2000 2>&1
echo "# the previous build:"
SIM=$BASE NO_PEER=1 OMP_WAIT_POLICY=active simulate/bench/bench.sh "2500 10000 40000 160000" 2000 2>&1
fi
rate() { OMP_WAIT_POLICY=active "$@" 2>&1 | tail -1 | awk '{print $(NF-1)}'; }
for t in 1 2; do for r in 1 2 3; do
  echo "box10k t=$t base $(rate $BASE run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --out /tmp/s.h5) new $(rate $root/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --out /tmp/s.h5)"
done; done
for t in 1 2; do for r in 1 2 3; do
  echo "vane small V=0.02 t=$t base $(rate $BASE run --scene $SC --init $SHEARED --speed 0.02 --steps 6000 --sample-every 6000 --run.threads $t --out /tmp/o.h5) new $(rate $root/bin/simulate run --scene $SC --init $SHEARED --speed 0.02 --steps 6000 --sample-every 6000 --run.threads $t --out /tmp/o.h5)"
done; done
# the vane-cell target of engine v2 (>= 2.5x the engine before it): if ORIGIN names that
# engine's bin/simulate (main at e9a791c, built in a worktree), the small vane wedge at
# V = 0.02 alternately with it, from a bed it sheared itself (ORIGIN_SHEARED; it reads
# neither today's scene keys nor files written by today's build) and its own scene file
if [ -n "${ORIGIN:-}" ] && [ -z "${QUICK:-}" ]; then for t in 1 2; do for r in 1 2 3; do
  echo "vane small V=0.02 t=$t origin $(rate $ORIGIN run --scene ${ORIGIN_SCENE:?} --init ${ORIGIN_SHEARED:?} --speed 0.02 --steps 6000 --sample-every 6000 --run.threads $t --out /tmp/o.h5) new $(rate $root/bin/simulate run --scene $SC --init $ORIGIN_SHEARED --speed 0.02 --steps 6000 --sample-every 6000 --run.threads $t --out /tmp/o.h5)"
done; done; fi
# the paper wedge (72,686 particles) at V = 0.005 from its pack, if PAPER_PACK names one
# (`make out/paper-wedge/pack.h5`, ~10-17 min)
if [ -n "${PAPER_PACK:-}" ] && [ -z "${QUICK:-}" ]; then for t in 1 2; do for r in 1 2; do
  echo "paper wedge V=0.005 t=$t base $(rate $BASE run --scene $root/data/scenes/paper-wedge.toml --init $PAPER_PACK --speed 0.005 --steps 1000 --sample-every 1000 --run.threads $t --out /tmp/o.h5) new $(rate $root/bin/simulate run --scene $root/data/scenes/paper-wedge.toml --init $PAPER_PACK --speed 0.005 --steps 1000 --sample-every 1000 --run.threads $t --out /tmp/o.h5)"
done; done; fi
[ -z "${QUICK:-}" ] && for t in 1 2; do
  echo "box10k hooke t=$t $(rate $root/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --material.normal hooke --run.dt_fraction 0.045 --out /tmp/s.h5) frictionless hertz $(rate $root/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --material.tangential none --out /tmp/s.h5) frictionless hooke $(rate $root/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --material.tangential none --material.normal hooke --run.dt_fraction 0.045 --out /tmp/s.h5)"
done
$B/peer-box.sh 5000 3 liggghts
echo "# end $(date -u +%FT%TZ)"
