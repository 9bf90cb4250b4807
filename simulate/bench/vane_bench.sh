#!/usr/bin/env bash
# Vane-cell benchmark: particle count and particle-steps/s at 1 and 2 threads for
# the small vane cell (data/scenes/small.toml, packed once by `simulate pack`, cached under
# out/bench/) and the paper wedge (data/scenes/paper-wedge.toml, ~72,000 particles at the
# paper's density). Packing the paper wedge takes hours on 2 cores, so the bench fills it
# directly with an fcc lattice of spacing d_max (solid fraction ~0.45, cached as a table) and
# times the first `steps` steps of the run at V = 0.01 (the bed collapses under gravity meanwhile;
# contacts per particle are then fewer than in the sheared bed: a mild overestimate).
# Projection for one speed of the paper's protocol with the automatic schedule
# (simulate/run/schedule.hpp): spin-up >= (K + 1) = 4 blocks of 10 d/(Omega Ri) (the minimum; a
# typical run needs ~10), then a window W = strain / gamma_dot with gamma_dot the tip-layer
# estimate (GAMMA_OVER_TIP = gamma_dot d / (Omega Ri), default 0.3 as measured in the small
# cell); wall time = N * steps / rate(2 threads).
# usage: simulate/bench/vane_bench.sh [steps (default 2000)] [speed V (default 0.01)]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
sim=$root/bin/simulate
steps=${1:-2000}
V=${2:-0.01}
g_over=${GAMMA_OVER_TIP:-0.3}
w=$root/out/bench; mkdir -p "$w"
export OMP_WAIT_POLICY=passive
rate_of() { awk '/particle-steps\/s$/ {print $(NF-1)}' "$1" | tail -1; }
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
printf "%-12s %8s %8s %14s\n" scene N threads steps_per_s
# small vane cell
# the cached pack is keyed by the scene's text, so an edited scene is packed again
spack=$w/small_pack.$(md5sum < "$root/data/scenes/small.toml" | cut -c1-8).h5
[ -f "$spack" ] || "$sim" pack --scene "$root/data/scenes/small.toml" --out "$spack" --quiet
for t in 1 2; do
  log=$w/vane_small.$t.log
  "$sim" run --scene "$root/data/scenes/small.toml" --run.threads $t --init "$spack" --speed "$V" \
    --steps $steps --sample-every $steps --out "$w/vs.h5" 2>"$log"
  n=$(awk '/steps of/ {print $5}' "$log" | tail -1)
  printf "%-12s %8s %8d %14.4g\n" vane_small "$n" $t "$(rate_of "$log")"
done
# paper wedge, lattice fill
fill=$w/paper_wedge_fill.tsv
if [ ! -f "$fill" ]; then
  python3 - "$fill" <<'PY'
import math, sys, random
random.seed(1)
d = 1e-3; dmax = 1.2 * d; Ri, Ro, H, rs, th = 27.5*d, 57.5*d, 38*d, 2*d, 0.5*d
alpha = 2*math.pi/6; a = dmax*math.sqrt(2)     # fcc cubic cell: nearest neighbours dmax apart
basis = [(0,0,0),(0.5,0.5,0),(0.5,0,0.5),(0,0.5,0.5)]
out = open(sys.argv[1], "w")
n = 0; m = 0.6*dmax
for i in range(int(Ro/a)+2):
  for j in range(int(Ro/a)+2):
    for k in range(int(H/a)+2):
      for b in basis:
        x, y, z = (i+b[0])*a, (j+b[1])*a, (k+b[2])*a + m
        r = math.hypot(x, y); t = math.atan2(y, x)
        if z > H or r > Ro - m or r < rs + m or t < 0.02 or t > alpha - 0.02: continue
        u = x*math.cos(alpha/2) + y*math.sin(alpha/2); v = -x*math.sin(alpha/2) + y*math.cos(alpha/2)
        if u < Ri + m and abs(v) < th + m: continue      # the blade at alpha/2
        # keep clear of the seams by a radius
        if r*math.sin(t) < m or r*math.sin(alpha - t) < m: continue
        out.write(f"{x:.9g} {y:.9g} {z:.9g} 0 0 0 0 0 0 {0.5*d*(0.8+0.4*random.random()):.9g}\n"); n += 1
print(f"paper wedge lattice fill: {n} particles", file=sys.stderr)
PY
fi
pw_steps=$steps
for t in 1 2; do
  log=$w/paper_wedge.$t.log
  "$sim" run --scene "$root/data/scenes/paper-wedge.toml" --run.threads $t --init "$fill" --speed "$V" \
    --steps $pw_steps --sample-every $pw_steps --out "$w/pw.h5" 2>"$log" || { echo "paper wedge run failed: $(tail -1 $log)"; break; }
  n=$(awk '/steps of/ {print $5}' "$log" | tail -1)
  printf "%-12s %8s %8d %14.4g\n" paper_wedge "$n" $t "$(rate_of "$log")"
done
rm -f "$w/vs.h5" "$w/vs.xdmf" "$w/pw.h5" "$w/pw.xdmf"
# projection of one speed of the paper protocol (paper wedge, 2 threads)
echo "# paper_wedge: a loose lattice fill collapsing under gravity has far fewer contacts than a sheared bed;"
echo "# its rate (and the projection below) is an upper bound, not a measurement of the dense bed"
r2=$(rate_of "$w/paper_wedge.2.log" 2>/dev/null || echo 0)
n=$(awk '/steps of/ {print $5}' "$w/paper_wedge.2.log" 2>/dev/null | tail -1)
dt=$(awk '/steps of/ {for (i=1;i<=NF;i++) if ($i=="(dt") {gsub(/,/,"",$(i+2)); print $(i+2)}}' "$w/paper_wedge.2.log" | tail -1)
awk -v V="$V" -v r="$r2" -v n="$n" -v dt="$dt" -v go="$g_over" 'BEGIN {
  d = 1e-3; Ri = 27.5*d; Hm = 25*d; om = V*sqrt(9.81*Hm)/d; tb = 10*d/(om*Ri);
  gam = go*om*Ri/d; W = 10/gam;
  for (nb = 4; nb <= 10; nb += 6) {
    T = nb*tb + W; st = T/dt;
    printf "# projection V=%g: spin-up %d blocks x %.3g s + window %.3g s = %.3g s simulated = %.3g steps; %d particles at %.3g particle-steps/s (2 threads) -> %.3g h wall\n", V, nb, tb, W, T, st, n, r, st*n/r/3600 }
}'
