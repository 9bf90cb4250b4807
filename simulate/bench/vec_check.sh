#!/usr/bin/env bash
# Are the contact law's batch loops (engine/contact_batch.hpp, eval_pairs and eval_walls: the loops after
# `#pragma GCC ivdep`) vectorised in every law variant with this build's compiler and flags?
# GCC reports it per instantiation (-fopt-info-vec); a scalar law costs 1.5x on the vane cell
# (on AVX2 it needs -fno-trapping-math: docs/DESIGN.md §13 "-fno-trapping-math: the contact
# law vectorised on AVX2"). Prints one line
# per loop; exit 1 if any variant of either is scalar.
# usage: simulate/bench/vec_check.sh   (from anywhere; reads the flags from make)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
flags=$(make --no-print-directory -s print-compile | sed "s/ -MMD -MP//")
log=$(mktemp); obj=$(mktemp); trap 'rm -f "$log" "$obj"' EXIT
# shellcheck disable=SC2086
$flags -c simulate/engine/forces.cpp -o "$obj" -fopt-info-vec-optimized-missed="$log"
ok=1
for pragma in $(grep -n '^#pragma GCC ivdep' simulate/engine/contact_batch.hpp | cut -d: -f1); do
  line=$((pragma + 1))
  # per instantiation GCC reports the loop once as vectorised (then once more for its
  # epilogue) or as missed
  vec=$(grep -c "contact_batch.hpp:$line:[0-9]*: optimized: loop vectorized using [0-9]* byte vectors" "$log" || true)
  miss=$(grep -c "contact_batch.hpp:$line:[0-9]*: missed: couldn't vectorize loop" "$log" || true)
  width=$(grep -o "contact_batch.hpp:$line:[0-9]*: optimized: loop vectorized using [0-9]* byte" "$log" | awk '{print $(NF-1)}' | sort -n | tail -1)
  main=$(grep "contact_batch.hpp:$line:[0-9]*: optimized: loop vectorized using ${width:-0} byte" "$log" | wc -l)
  echo "contact law batch (contact_batch.hpp:$line): vectorised (${width:-0}-byte vectors) in $main law variants, scalar in $miss"
  { [ "$miss" -eq 0 ] && [ "$vec" -gt 0 ]; } || ok=0
done
[ "$ok" = 1 ]
