#!/usr/bin/env bash
# The local-rheology study of the shear box (docs/shear.md "The study"): for each condition
# phi:gamma_dot, pack a box of data/scenes/shear.toml at phi, shear it, average the whole box
# and its layers, then fit every whole-box point together; the small results (fields, logs,
# closures) are kept under RESULTS with their provenance (the writers' versions are in them).
# usage: scripts/local_rheology.sh OUT RESULTS "phi:gamma_dot ..." [box d (default 12)]
#        [steps at 10 s-1 (default 300000)]
set -euo pipefail
out=$1; results=$2; conditions=$3; box=${4:-12}; steps10=${5:-300000}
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
  steps=$(( steps10 * 10 / ${gd%.*} )); every=$(( steps / 400 ))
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
