#!/usr/bin/env bash
# Vane-cell benchmark: particle count and particle-steps/s at 1 and 2 threads for
# - the small vane cell (data/scenes/small.toml, packed once by `simulate pack`, cached under
#   out/bench/), `steps` steps at speed V from the pack;
# - the paper wedge (data/scenes/paper-wedge.toml, ~72,000 particles) as the dense bed of a real
#   pack, sheared: the pack (PAPER_PACK, or out/bench/paper_wedge_pack.<scene hash>.h5, packed by
#   `simulate pack` if missing: hours on 2 cores) is first run S0 steps at V (cached under
#   out/bench/, keyed by the pack's path, size and mtime, the scene text, V and S0), and the
#   `steps` steps after that are timed (row paper_sheared).
# Then the projected wall time at 2 threads of one run at each speed of the paper's protocol
# (pipeline.speeds of the scene) and their total, with the automatic schedule
# (simulate/run/schedule.hpp): spin-up >= (K + 1) = 4 blocks of 10 d/(Omega Ri) (the minimum; a
# typical run needs ~10), then a window W = strain / gamma_dot (strain 10, the default of
# `simulate run --strain`) with gamma_dot the tip-layer estimate (GAMMA_OVER_TIP = gamma_dot d /
# (Omega Ri), default 0.3 as measured in the small cell); wall time = N * steps / rate(2 threads).
# usage: [PAPER_PACK=pack.h5] [S0=20000] [GAMMA_OVER_TIP=0.3] \
#        simulate/bench/vane_bench.sh [steps (default 2000)] [speed V (default 0.01)]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
sim=$root/bin/simulate
steps=${1:-2000}
V=${2:-0.01}
S0=${S0:-20000}
g_over=${GAMMA_OVER_TIP:-0.3}
paper=$root/data/scenes/paper-wedge.toml
w=$root/out/bench; mkdir -p "$w"
export OMP_WAIT_POLICY=passive
die() { echo "vane_bench: error: $*" >&2; exit 1; }
[ -x "$sim" ] || die "$sim is missing (build it first: make)"
rate_of() { awk '/particle-steps\/s$/ {print $(NF-1)}' "$1" | tail -1; }
n_of() { awk '/steps of/ {print $5}' "$1" | tail -1; }
dt_of() { awk '/steps of/ {for (i=1;i<=NF;i++) if ($i=="(dt") {gsub(/,/,"",$(i+2)); print $(i+2)}}' "$1" | tail -1; }
# simulate run with its stderr in LOG; a failed run (or one that printed no rate) ends the bench
run_logged() {
  local log=$1; shift
  "$sim" run "$@" 2>"$log" || die "simulate run failed (log $log): $(tail -1 "$log")"
  [ -n "$(rate_of "$log")" ] || die "simulate run printed no particle-steps/s (log $log)"
}
# one key of a TOML section as a space-separated list ("[a, b]" -> "a b"; one line only)
toml_get() {
  awk -v sec="$1" -v key="$2" '
    /^[ \t]*\[/ { s = $0; sub(/#.*/, "", s); gsub(/[][ \t]/, "", s); next }
    s == sec && $0 ~ "^[ \t]*" key "[ \t]*=" {
      v = $0; sub(/^[^=]*=/, "", v); sub(/#.*/, "", v); gsub(/[][,"]/, " ", v)
      gsub(/^[ \t]+|[ \t]+$/, "", v); gsub(/[ \t]+/, " ", v); print v; exit }' "$3"
}
# the paper wedge's pack: PAPER_PACK, or one cached per scene text (made below if missing)
ppack=${PAPER_PACK:-$w/paper_wedge_pack.$(md5sum < "$paper" | cut -c1-8).h5}
[ -z "${PAPER_PACK:-}" ] || [ -f "$ppack" ] || die "PAPER_PACK=$ppack: no such file"
# the timed runs' outputs go, whatever happens
trap 'rm -f "$w/vs.h5" "$w/vs.xdmf" "$w/ps.h5" "$w/ps.xdmf"' EXIT
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
printf "%-14s %8s %8s %14s\n" scene N threads steps_per_s
# small vane cell
# the cached pack is keyed by the scene's text, so an edited scene is packed again
spack=$w/small_pack.$(md5sum < "$root/data/scenes/small.toml" | cut -c1-8).h5
[ -f "$spack" ] || "$sim" pack --scene "$root/data/scenes/small.toml" --out "$spack" --quiet ||
  die "simulate pack of data/scenes/small.toml failed"
for t in 1 2; do
  log=$w/vane_small.$t.log
  run_logged "$log" --scene "$root/data/scenes/small.toml" --run.threads $t --init "$spack" \
    --speed "$V" --steps "$steps" --sample-every "$steps" --out "$w/vs.h5"
  printf "%-14s %8s %8d %14.4g\n" vane_small "$(n_of "$log")" $t "$(rate_of "$log")"
done
# paper wedge: a real pack (`simulate pack` writes it atomically: a killed pack leaves none)
if [ -z "${PAPER_PACK:-}" ]; then
  if [ ! -f "$ppack" ]; then
    echo "vane_bench: packing the paper wedge into $ppack: this takes hours (progress in $w/paper_wedge_pack.log; PAPER_PACK=pack.h5 uses an existing pack)" >&2
    "$sim" pack --scene "$paper" --out "$ppack" 2>"$w/paper_wedge_pack.log" ||
      die "simulate pack of $paper failed (log $w/paper_wedge_pack.log): $(tail -1 "$w/paper_wedge_pack.log")"
  fi
fi
# ... sheared S0 steps at V, so that the timed bed is dense and sheared around the vane (contacts
# per particle as in a production run). The output of `simulate run` is a valid --init of the same
# scene: it stores Omega and the snapshot's time, and --init turns the particles back by the vane
# angle (simulate/run/io.cpp, place_vane_init), so the timed run starts with the vane at 0 and
# the bed as it was. (Tangential contact springs start afresh; --checkpoint/--resume would keep
# them, but a resume refuses other run options, e.g. another --steps.)
key=$( { realpath "$ppack"; stat -c '%s %Y' "$ppack"; md5sum < "$paper"; echo "$V $S0"; } | md5sum | cut -c1-8)
sheared=$w/paper_sheared.$key.h5
if [ ! -f "$sheared" ]; then
  echo "vane_bench: shearing the paper wedge pack $ppack for $S0 steps at V = $V into $sheared (cached)" >&2
  run_logged "$w/paper_sheared.$key.log" --scene "$paper" --init "$ppack" --speed "$V" \
    --steps "$S0" --sample-every "$S0" --out "$sheared"
fi
for t in 1 2; do
  log=$w/paper_sheared.$t.log
  run_logged "$log" --scene "$paper" --run.threads $t --init "$sheared" --speed "$V" \
    --steps "$steps" --sample-every "$steps" --out "$w/ps.h5"
  printf "%-14s %8s %8d %14.4g\n" paper_sheared "$(n_of "$log")" $t "$(rate_of "$log")"
done
# projection of the paper protocol (paper wedge, 2 threads). The rate is that of the sheared dense
# bed, so the projection is no longer an upper bound (as the old lattice fill's was); it takes the
# rate at V for every speed.
log2=$w/paper_sheared.2.log
r2=$(rate_of "$log2"); n=$(n_of "$log2"); dt=$(dt_of "$log2")
speeds=$(toml_get pipeline speeds "$paper"); d=$(toml_get particles d_mean "$paper")
Ri=$(toml_get geometry Ri "$paper"); Hm=$(toml_get geometry Hm "$paper"); g=$(toml_get run gravity "$paper")
for v in speeds d Ri Hm g; do [ -n "${!v}" ] || die "no $v in $paper"; done
[ -n "$dt" ] || die "no time step in $log2"
awk -v sp="$speeds" -v r="$r2" -v n="$n" -v dt="$dt" -v go="$g_over" -v d="$d" -v Ri="$Ri" \
    -v Hm="$Hm" -v g="$g" -v V0="$V" -v S0="$S0" 'BEGIN {
  printf "# projection: paper_sheared at V = %g after %d steps of shear, %d particles at %.4g particle-steps/s (2 threads), dt = %.4g s\n", V0, S0, n, r, dt
  printf "# one run per speed: spin-up 4 (minimum) or 10 (typical) blocks, then the window of strain 10\n"
  printf "%-8s %9s %9s %11s %9s %11s %9s\n", "V", "block_s", "window_s", "steps_4", "wall_h_4", "steps_10", "wall_h_10"
  k = split(sp, v, " "); t4 = 0; t10 = 0
  for (i = 1; i <= k; i++) {
    om = v[i]*sqrt(g*Hm*d)/d; tb = 10*d/(om*Ri*d); gam = go*om*Ri*d/d; W = 10/gam
    s4 = (4*tb + W)/dt; s10 = (10*tb + W)/dt; h4 = s4*n/r/3600; h10 = s10*n/r/3600; t4 += h4; t10 += h10
    printf "%-8g %9.3g %9.3g %11.4g %9.3g %11.4g %9.3g\n", v[i], tb, W, s4, h4, s10, h10 }
  printf "%-8s %9s %9s %11s %9.3g %11s %9.3g\n", "total", "", "", "", t4, "", t10
}'
