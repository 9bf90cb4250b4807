#!/usr/bin/env bash
# Shear-box benchmark: particle-steps/s per thread of the Lees-Edwards box of
# data/scenes/shear.toml (14 x 14 x 14 d at phi 0.58: ~2,900 particles) in steady shear, at 1
# and 2 threads, beside the sheared small vane wedge (data/scenes/small.toml at V = 0.02) timed
# the same way: the homogeneous cell must not cost more per particle-step than the vane.
# Each is run from its pack (made once, cached under out/bench/ keyed by the scene's text) for
# `warm` steps and for `warm` + `steps` steps: the rate is that of the last `steps`, the flow
# established (N steps / the difference of the two runs' wall times).
# usage: simulate/bench/shear_bench.sh [steps timed (default 20000)] [warm (default 40000)]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
sim=$root/bin/simulate
steps=${1:-20000}
warm=${2:-40000}
w=$root/out/bench; mkdir -p "$w"
export OMP_WAIT_POLICY=passive
wall_of() { awk '/particle-steps\/s$/ {print $(NF-3)}' "$1" | tail -1; }
n_of() { awk '/particle-steps\/s$/ {print $5}' "$1" | tail -1; }
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
printf "%-20s %6s %8s %14s %20s\n" scene N threads steps_per_s steps_per_s_thread
sh=$root/data/scenes/shear.toml; shx="--geometry.box 14,14,14 --shear.phi 0.58"
spack=$w/shear_pack.$(md5sum < "$sh" | cut -c1-8).h5
[ -f "$spack" ] || "$sim" pack --scene "$sh" $shx --out "$spack" --quiet
vsc=$root/data/scenes/small.toml
vpack=$w/small_pack.$(md5sum < "$vsc" | cut -c1-8).h5
[ -f "$vpack" ] || "$sim" pack --scene "$vsc" --out "$vpack" --quiet
out=$w/shear_bench_out.h5; log=$w/shear_bench.log
timed() {  # name threads args...: the rate of the last $steps steps after $warm
  local name=$1 t=$2; shift 2
  "$sim" run "$@" --steps "$warm" --sample-every "$warm" --run.threads "$t" --out "$out" \
    2> "$log" >/dev/null
  local a; a=$(wall_of "$log")
  "$sim" run "$@" --steps $((warm + steps)) --sample-every $((warm + steps)) --run.threads "$t" \
    --out "$out" 2> "$log" >/dev/null
  local b n r; b=$(wall_of "$log"); n=$(n_of "$log")
  r=$(echo "$n * $steps / ($b - $a)" | bc -l)
  printf "%-20s %6s %8s %14.4g %20.4g\n" "$name" "$n" "$t" "$r" "$(echo "$r / $t" | bc -l)"
}
for t in 1 2; do
  timed shear-box "$t" --scene "$sh" $shx --init "$spack"
  timed "vane small V=0.02" "$t" --scene "$vsc" --init "$vpack" --speed 0.02
done
rm -f "$out" "${out%.h5}.xdmf" "$log"
