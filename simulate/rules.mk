# simulate: benchmark (its measurements: docs/performance.md): particle-steps/s and bytes per
# particle for the box pour at growing N, 1 and 2 threads, the shared peer scene box10k and
# LIGGGHTS if present; first, whether the contact law is vectorised (vec_check.sh).
.PHONY: bench-simulate
## bench-simulate: the engine's rate and memory on box pours of growing N, box10k, LIGGGHTS
bench-simulate: bin/simulate
	-simulate/bench/vec_check.sh
	simulate/bench/bench.sh
BENCHES += bench-simulate
# vane cell and paper wedge (the sheared bed of a real pack: the pipeline's when it exists,
# else one cached under out/bench/): particle-steps/s at 1 and 2 threads, projected wall time
.PHONY: bench-vane
## bench-vane: the engine's rate on the small vane wedge and the paper wedge, projected time
bench-vane: bin/simulate
	PAPER_PACK=$(firstword $(wildcard out/paper-wedge/pack.h5)) simulate/bench/vane_bench.sh
BENCHES += bench-vane
# the shear box (Lees-Edwards) against the sheared small vane wedge, per thread
.PHONY: bench-shear
## bench-shear: the shear box's rate per thread beside the sheared small vane wedge's
bench-shear: bin/simulate
	simulate/bench/shear_bench.sh
BENCHES += bench-shear
# the pair law in double against float (whether a mixed-precision kernel can pay)
.PHONY: bench-precision
## bench-precision: the Hertz-Mindlin law of a batch in double and in float, ns per contact
bench-precision: simulate/bench/law_precision.cpp
	@mkdir -p $(B)/bench
	$(CXX) $(filter-out -MMD -MP,$(CXXFLAGS)) -o $(B)/bench/law_precision $<
	$(B)/bench/law_precision
BENCHES += bench-precision
# simulate import reads gzipped dumps through zlib (HDF5 links it already)
LDLIBS += -lz
# MPI: OpenMP threads against MPI ranks, run alternately by one script, and the halo at 2
# ranks (with an MPI build)
.PHONY: bench-mpi
## bench-mpi: OpenMP threads against MPI ranks, and the halo at 2 ranks (MPI build)
bench-mpi: bin/simulate
	@if [ "$(MPI)" = 1 ]; then PAPER_PACK=$(wildcard out/paper-wedge/pack.h5) simulate/bench/mpi.sh; else echo "bench-mpi: no MPI build (MPI=0)"; fi
BENCHES += bench-mpi
