# simulate: benchmark (README "Measured performance"): particle-steps/s and bytes per particle for the box
# pour at growing N, 1 and 2 threads, the shared peer scene box10k and LIGGGHTS if present.
.PHONY: bench-simulate
bench-simulate: bin/simulate
	-simulate/bench/vec_check.sh
	simulate/bench/bench.sh
BENCHES += bench-simulate
# vane cell and paper wedge: particle-steps/s at 1 and 2 threads, projected wall time
.PHONY: bench-vane
bench-vane: bin/simulate
	simulate/bench/vane_bench.sh
BENCHES += bench-vane
# simulate import reads gzipped dumps through zlib (HDF5 links it already)
LDLIBS += -lz
# MPI: OpenMP against MPI ranks in one sitting, and the halo at 2 ranks (with an MPI build)
.PHONY: bench-mpi
bench-mpi: bin/simulate
	@if [ "$(MPI)" = 1 ]; then PAPER_PACK=$(wildcard out/paper-wedge/pack.h5) simulate/bench/mpi.sh; else echo "bench-mpi: no MPI build (MPI=0)"; fi
BENCHES += bench-mpi
