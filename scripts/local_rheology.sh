#!/usr/bin/env bash
# The local-rheology study (docs/shear.md "The study", docs/chute.md): for each condition
# phi:gamma_dot, pack a box of data/scenes/shear.toml at phi, shear it, average the whole box
# and its layers, then fit every whole-box point together, and again for phi_c on a grid
# (PHI_C_GRID: the T scaling and the viscosity against the distance to jamming); for each
# chute angle, let the layer of data/scenes/chute.toml flow from one pack, check that it is
# steady and average its layers in height, then fit the chutes' bulk layers together. The
# small results (fields, logs, closures) are kept under RESULTS with their provenance (the
# writers' versions are in them).
# usage: scripts/local_rheology.sh OUT RESULTS "phi:gamma_dot ..." ["angle ..."]
#        [box d (default 12)] [steps at 10 s-1 (default 300000)]
set -euo pipefail
out=$1; results=$2; conditions=$3; angles=${4:-}; box=${5:-12}; steps10=${6:-300000}
PHI_C_GRID=${PHI_C_GRID:-0.627 0.63 0.635 0.64 0.65}
bin=${BIN:-bin}
scene=data/scenes/shear.toml
export OMP_WAIT_POLICY=passive
mkdir -p "$out" "$results"
whole=()
for c in $conditions; do
  phi=${c%%:*}; gd=${c##*:}
  tag=phi${phi}_g${gd}; d=$out/$tag; mkdir -p "$d"
  keys="--geometry.box $box,$box,$box --shear.phi $phi --shear.gamma_dot $gd"
  # the same strain at every rate (16 at the default), 400 snapshots, averaged from a strain of 4
  steps=$(awk -v s="$steps10" -v g="$gd" 'BEGIN {print int(s * 10 / g)}'); every=$(( steps / 400 ))
  [ -f "$d/pack.h5" ] || "$bin/simulate" pack --scene "$scene" $keys --out "$d/pack.h5" 2> "$d/pack.log"
  [ -f "$d/samples.h5" ] || "$bin/simulate" run --scene "$scene" $keys --init "$d/pack.h5" \
    --steps "$steps" --sample-every "$every" --out "$d/samples.h5" 2> "$d/run.log"
  "$bin/average" --in "$d/samples.h5" --first 100 --bin 1000 --strain-min 0 --quiet --out "$d/whole.h5"
  "$bin/average" --in "$d/samples.h5" --first 100 --bin 3 --strain-min 0 --quiet --out "$d/layers.h5"
  mkdir -p "$results/$tag"
  cp "$d/whole.h5" "$d/layers.h5" "$results/$tag/"
  grep -v "%" "$d/run.log" > "$results/$tag/run.log" || true
  cp "$d/pack.log" "$results/$tag/pack.log"
  whole+=("$results/$tag/whole.h5")
  echo "local-rheology: $tag done" >&2
done
"$bin/fit" --fields "${whole[@]}" --out "$results/closures.h5" --tsv "$results/closures.tsv" \
  --skip-failed 2> "$results/fit.log"
echo "local-rheology: closures of ${#whole[@]} conditions in $results/closures.tsv" >&2
mkdir -p "$results/phi_c"
for pc in $PHI_C_GRID; do
  "$bin/fit" --fields "${whole[@]}" --phi_c "$pc" --out "$out/closures_phic$pc.h5" \
    --tsv "$results/phi_c/closures_$pc.tsv" --skip-failed 2> "$results/phi_c/fit_$pc.log"
done
[ -n "$angles" ] || exit 0
# the chutes: one pack, each angle 4 s of flow (200 snapshots), its last 1.5 s averaged
cscene=data/scenes/chute.toml; cd_=$out/chute; mkdir -p "$cd_"
[ -f "$cd_/pack.h5" ] || "$bin/simulate" pack --scene "$cscene" --out "$cd_/pack.h5" 2> "$cd_/pack.log"
dt=$(h5dump -a /dt "$cd_/pack.h5" | awk '/\(0\)/ {print $2}')
csteps=$(awk -v dt="$dt" 'BEGIN {n = int(4.0 / dt / 200); print 200 * n}'); cevery=$(( csteps / 200 ))
layers=()
for a in $angles; do
  tag=chute_a$a; d=$cd_/$tag; mkdir -p "$d" "$results/$tag"
  [ -f "$d/samples.h5" ] || "$bin/simulate" run --scene "$cscene" --chute.angle "$a" \
    --init "$cd_/pack.h5" --steps "$csteps" --sample-every "$cevery" --out "$d/samples.h5" 2> "$d/run.log"
  "$bin/average" --in "$d/samples.h5" --first 125 --bin 2 --strain-min 0 --quiet --out "$d/layers.h5"
  cp "$d/layers.h5" "$results/$tag/"
  grep -v "%" "$d/run.log" > "$results/$tag/run.log" || true
  cp "$cd_/pack.log" "$results/$tag/pack.log"
  /usr/bin/python3 scripts/chute_steady.py "$d/samples.h5" 125 > "$results/$tag/steady.txt" || true
  layers+=("$results/$tag/layers.h5")
  echo "local-rheology: $tag done ($(cat "$results/$tag/steady.txt"))" >&2
done
"$bin/fit" --fields "${layers[@]}" --out "$results/closures_chute.h5" \
  --tsv "$results/closures_chute.tsv" --skip-failed 2> "$results/fit_chute.log"
echo "local-rheology: closures of ${#layers[@]} chutes in $results/closures_chute.tsv" >&2
