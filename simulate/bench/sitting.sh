set -u
B=/work/shared/bench; SC=/work/main/data/scenes/small.toml
echo "# sitting $(date -u +%FT%TZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
cd /work/main && OMP_WAIT_POLICY=active simulate/bench/bench.sh "2500 10000 40000" 2000 2>&1 | grep -v liggghts
rate() { OMP_WAIT_POLICY=active "$@" 2>&1 | tail -1 | awk '{print $(NF-1)}'; }
for t in 1 2; do for r in 1 2 3; do
  echo "box10k t=$t base $(rate /work/base/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --out /tmp/s.h5) new $(rate /work/main/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --out /tmp/s.h5)"
done; done
for t in 1 2; do for r in 1 2 3; do
  echo "vane small V=0.02 t=$t base $(rate /work/base/bin/simulate run --scene $SC --init /tmp/vb/bsheared.h5 --speed 0.02 --steps 6000 --sample-every 6000 --run.threads $t --out /tmp/o.h5) new $(rate /work/main/bin/simulate run --scene $SC --init /tmp/vb/bsheared.h5 --speed 0.02 --steps 6000 --sample-every 6000 --run.threads $t --out /tmp/o.h5)"
done; done
for t in 1 2; do
  echo "box10k hooke t=$t $(rate /work/main/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --material.normal hooke --run.dt_fraction 0.045 --out /tmp/s.h5) frictionless hertz $(rate /work/main/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --material.tangential none --out /tmp/s.h5) frictionless hooke $(rate /work/main/bin/simulate run --scene $B/box10k.toml --run.threads $t --init $B/box10k.tsv --steps 5000 --sample-every 5000 --material.tangential none --material.normal hooke --run.dt_fraction 0.045 --out /tmp/s.h5)"
done
$B/peer-box.sh 5000 3 liggghts
echo "# end $(date -u +%FT%TZ)"
