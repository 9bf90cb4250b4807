#!/usr/bin/env bash
# Whether this build's results are bit for bit a previous build's (a structural change keeps
# results, docs/DESIGN.md §5): the packs and sheared runs of the small wedge, the whole small
# cell and the box pour, at 1 and 2 threads, every contact law the scenes can choose, and a
# 2-rank run of the wedge with MPI; /snapshots, /contacts and /monitor of each pair of
# outputs compared with h5diff. Prints one line per comparison and exits 1 if any differs.
# usage: BASE=/path/to/previous/bin/simulate simulate/bench/identity.sh [work folder]
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
BASE=${BASE:?set BASE to the bin/simulate of the previous build}
NEW=${NEW:-$root/bin/simulate}
W=${1:-$(mktemp -d)}; mkdir -p "$W"
S=$root/data/scenes; bad=0
export OMP_WAIT_POLICY=PASSIVE
same() {  # name file-a file-b: the compared groups of both
  local g r=ok
  for g in /snapshots /contacts /monitor; do
    if h5ls "$2$g" >/dev/null 2>&1; then
      h5diff -q "$2" "$3" "$g" >/dev/null 2>&1 || r="differs in $g"
    elif h5ls "$3$g" >/dev/null 2>&1; then r="$g only in the new output"; fi
  done
  echo "$1: $r"; [ "$r" = ok ] || bad=1
}
both() {  # name args...: run the command with both builds, compare their outputs
  local name=$1; shift
  "$BASE" "$@" --out "$W/$name.base.h5" 2>"$W/$name.base.log" || { echo "$name: base failed"; bad=1; return; }
  "$NEW" "$@" --out "$W/$name.new.h5" 2>"$W/$name.new.log" || { echo "$name: new failed"; bad=1; return; }
  same "$name" "$W/$name.base.h5" "$W/$name.new.h5"
}
for t in 1 2; do
  both pack-wedge-t$t pack --scene $S/small.toml --run.threads $t
  both pack-whole-t$t pack --scene $S/small.toml --geometry.wedge_blades 6 --run.threads $t
  both pack-box-t$t pack --scene $S/box.toml --particles.count 1500 --run.threads $t
done
run="run --speed 0.04 --steps 3000 --sample-every 1000"
for t in 1 2; do
  both run-wedge-t$t $run --scene $S/small.toml --init "$W/pack-wedge-t2.base.h5" --run.threads $t
  both run-whole-t$t $run --scene $S/small.toml --geometry.wedge_blades 6 --init "$W/pack-whole-t2.base.h5" --run.threads $t
  both run-box-t$t run --steps 3000 --sample-every 1000 --scene $S/box.toml --particles.count 1500 --init "$W/pack-box-t2.base.h5" --run.threads $t
  both run-wedge-rolling-t$t $run --scene $S/small.toml --init "$W/pack-wedge-t2.base.h5" --run.threads $t --material.rolling epsd --material.rolling_friction 0.1
  both run-box-hooke-t$t run --steps 3000 --sample-every 1000 --scene $S/box.toml --particles.count 1500 --init "$W/pack-box-t2.base.h5" --run.threads $t --material.normal hooke --run.dt_fraction 0.045
  both run-box-frictionless-t$t run --steps 3000 --sample-every 1000 --scene $S/box.toml --particles.count 1500 --init "$W/pack-box-t2.base.h5" --run.threads $t --material.tangential none
done
if command -v mpirun >/dev/null && [ -x "$root/scripts/mpirun.sh" ]; then
  for b in base new; do
    sim=$BASE; [ $b = new ] && sim=$NEW
    "$root/scripts/mpirun.sh" 2 "$sim" $run --scene $S/small.toml --init "$W/pack-wedge-t2.base.h5" --run.threads 1 --out "$W/mpi2.$b.h5" 2>"$W/mpi2.$b.log" || { echo "mpi2: $b failed"; bad=1; }
  done
  [ -f "$W/mpi2.new.h5" ] && same mpi2-t1 "$W/mpi2.base.h5" "$W/mpi2.new.h5"
fi
echo "outputs in $W"
exit $bad
