# vanecell — one non-recursive Makefile: tools, tests, benchmarks and the pipeline.
# `make` builds bin/*; `make demo` runs the small scene end to end; `make test` runs every test;
# `make help` lists every target and variable.
#
# Conventions. Every other make file is included by wildcard, never by name: mk/*.mk (the
# studies that span the tools: campaign, crosscheck, faults, tradeoff), then <area>/rules.mk
# (an area's own targets: benchmarks, figures), each set in name order; a file may use what
# this Makefile defines above the includes and BENCHES, never what another included file
# defines. `make help` is made from the comments that start with "## " in any of them: each is
# "## NAME: one line", NAME a target (or VAR=VALUE for a variable), written beside its rule.
.DELETE_ON_ERROR:
.SUFFIXES:
SHELL := /bin/bash
.DEFAULT_GOAL := all
# The goals given (none: all). `make help` alone writes nothing, not even the stamps below.
GOALS := $(or $(MAKECMDGOALS),all)
WRITES_STAMPS := $(filter-out help,$(GOALS))

CXX      ?= g++
## OPT="-O3 -march=native": optimisation flags (objects rebuild when they change)
OPT      ?= -O3 -march=native
HDF5_CFLAGS := $(shell pkg-config --cflags hdf5 2>/dev/null)
HDF5_LIBS   := $(shell pkg-config --libs hdf5 2>/dev/null)
# HDF5 is linked from its static archive where libhdf5-dev ships one (Debian does): the
# shared library's S3 driver brings 30 shared libraries that no tool calls and that every
# process keeps resident (docs/DESIGN.md §13 "HDF5 linked statically"). HDF5_STATIC=0 links
# the shared library.
HDF5_A      := $(firstword $(wildcard $(patsubst -L%,%/libhdf5.a,$(filter -L%,$(HDF5_LIBS)))))
## HDF5_STATIC=0: link HDF5's shared library, not its static archive
HDF5_STATIC ?= $(if $(HDF5_A),1,0)
ifeq ($(HDF5_STATIC),1)
HDF5_LIBS   := $(HDF5_A) -lsz -laec -lz -ldl
endif
CPPFLAGS := -I. -Icommon -isystem /usr/include/eigen3 $(HDF5_CFLAGS)
# -fno-math-errno and -fno-trapping-math change no result (no -ffast-math: IEEE arithmetic,
# no reassociation); they let GCC evaluate a square root or a division on both sides of a
# select. Without -fno-trapping-math the contact law's batch (engine/contact_batch.hpp, eval_pairs) stays
# scalar on AVX2, which has no masked arithmetic (docs/DESIGN.md §13 "-fno-trapping-math: the
# contact law vectorised on AVX2"). No tool reads the FP exception flags.
CXXFLAGS := -std=c++17 $(OPT) -fno-math-errno -fno-trapping-math -g -fopenmp -Wall -Wextra -MMD -MP
LDFLAGS  := -fopenmp
LDLIBS   := $(HDF5_LIBS) -lgsl -lgslcblas -lm

# MPI (docs/DESIGN.md §5 "Domains"): with an MPI compiler wrapper (Debian libopenmpi-dev)
# bin/simulate is built with MPI as well; it initialises MPI only when an MPI launcher
# started it, so a plain run is the serial engine. MPI=0 builds without MPI.
## MPI=0: build without MPI (default: with MPI where mpicxx exists)
MPI ?= $(if $(shell command -v mpicxx 2>/dev/null),1,0)
ifeq ($(MPI),1)
CPPFLAGS += -DVC_MPI -DOMPI_SKIP_MPICXX=1 $(patsubst -I%,-isystem %,$(shell mpicxx --showme:compile))
LDLIBS   += $(filter-out -lmpi_cxx,$(shell mpicxx --showme:link))
endif

B ?= build
# Where the tools and test binaries go (make test-sanitize builds into bin-asan/).
BIN ?= bin
TOOLS := simulate average fit solve_profile
AREAS := common $(TOOLS)

# Library sources of an area: every .cpp of its folder but main.cpp and its bench/ programs.
lib_srcs = $(filter-out $(1)/main.cpp $(1)/bench/%,$(wildcard $(1)/*.cpp $(1)/*/*.cpp))
lib_objs = $(patsubst %.cpp,$(B)/%.o,$(call lib_srcs,$(1)))
# Which libraries each tool links (common last).
LIBS_simulate      := simulate common
LIBS_average       := average common
LIBS_fit           := fit common
LIBS_solve_profile := solve_profile common
LIBS_common        := common
# Cross-tool test areas (tests only): the extremes suite links every library.
LIBS_extremes      := simulate average fit solve_profile common
# End-to-end regression of the small cell (runs the tools as a user would).
LIBS_pipeline      := common

define area_rules
$(B)/lib$(1).a: $(call lib_objs,$(1))
	@mkdir -p $$(@D)
	rm -f $$@ && ar rcs $$@ $$^
endef
$(foreach a,$(AREAS),$(eval $(call area_rules,$(a))))

define tool_rules
$(BIN)/$(1): $(B)/$(1)/main.o $(foreach l,$(LIBS_$(1)),$(B)/lib$(l).a)
	@mkdir -p $$(@D)
	$$(CXX) $$(LDFLAGS) -o $$@ $$^ $$(LDLIBS)
endef
$(foreach t,$(TOOLS),$(eval $(call tool_rules,$(t))))

# Tests: one Catch2 binary per area, built from tests/<area>/*.cpp.
TEST_AREAS := $(foreach a,$(AREAS) extremes pipeline,$(if $(wildcard tests/$(a)/*.cpp),$(a)))
define test_rules
$(BIN)/test_$(1): $(B)/tests/catch_main.o $(patsubst %.cpp,$(B)/%.o,$(wildcard tests/$(1)/*.cpp)) \
               $(foreach l,$(LIBS_$(1)),$(B)/lib$(l).a)
	@mkdir -p $$(@D)
	$$(CXX) $$(LDFLAGS) -o $$@ $$^ $$(LDLIBS)
endef
$(foreach a,$(TEST_AREAS),$(eval $(call test_rules,$(a))))
# The MPI tests (MPI=1): their own main (MPI around Catch2), run at 2 ranks by
# tests/mpi/launch.sh.
# The faults of a decomposed run (tests/mpi/faults/): a plain test binary that starts
# scripts/mpirun.sh itself; its [.slow] cases run in `make test-faults-mpi`.
ifeq ($(MPI),1)
MPI_TESTS := $(BIN)/test_mpi $(BIN)/test_mpi_faults
$(BIN)/test_mpi: $(patsubst %.cpp,$(B)/%.o,$(wildcard tests/mpi/*.cpp)) $(B)/libsimulate.a $(B)/libcommon.a
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) -o $@ $^ $(LDLIBS)
$(BIN)/test_mpi_faults: $(B)/tests/catch_main.o $(patsubst %.cpp,$(B)/%.o,$(wildcard tests/mpi/faults/*.cpp)) \
                        $(B)/libsimulate.a $(B)/libcommon.a
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) -o $@ $^ $(LDLIBS)
endif

# The git version goes into provenance; the stamp changes only when the version does.
# The version of the tools is the last commit that touched their code (plus -dirty for
# uncommitted code changes): a commit of data, docs or tests does not make every result stale.
CODE_DIRS   := common simulate average fit solve_profile
GIT_VERSION := $(or $(shell git log -1 --format=%h -- $(CODE_DIRS) 2>/dev/null),unknown)$(shell git diff --quiet HEAD -- $(CODE_DIRS) 2>/dev/null || echo -dirty)
# (Written while the Makefile is read, and only when the version differs, so that nothing is
# remade when it has not changed: a phony prerequisite here would relink every tool on every
# make.)
ifneq ($(WRITES_STAMPS),)
$(shell mkdir -p $(B) && { [ "$$(cat $(B)/git_version.txt 2>/dev/null)" = "$(GIT_VERSION)" ] || echo "$(GIT_VERSION)" > $(B)/git_version.txt; })
endif
$(B)/common/provenance.o: $(B)/git_version.txt
$(B)/common/provenance.o: CPPFLAGS += -DVANECELL_GIT_VERSION='"$(GIT_VERSION)"'
# Black-box tests find the tools here.
$(B)/tests/%.o: CPPFLAGS += -DVANECELL_BIN_DIR='"$(abspath $(BIN))"' -DVANECELL_ROOT='"$(abspath .)"'

# The compiler and its flags, written the same way: an object compiled with other flags (OPT,
# CXXFLAGS) is stale.
COMPILE_ID := $(CXX) $(CXXFLAGS)
ifneq ($(WRITES_STAMPS),)
$(shell mkdir -p $(B) && { [ "$$(cat $(B)/compile_flags.txt 2>/dev/null)" = '$(COMPILE_ID)' ] || echo '$(COMPILE_ID)' > $(B)/compile_flags.txt; })
endif

$(B)/%.o: %.cpp $(B)/compile_flags.txt
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c -o $@ $<

# ---------------------------------------------------------------------------------------------
# The pipeline (docs/DESIGN.md §1, §2): pack -> per speed samples -> fields -> closures ->
# profiles -> figures. SCENE selects data/scenes/$(SCENE).toml, SPEEDS defaults to the scene's
# [pipeline] speeds. Every file depends on the tool that makes it, its inputs and the scene,
# so `make -j` reruns exactly what is stale; each rule echoes the tool command it runs.
## SCENE=small: data/scenes/$(SCENE).toml: small, paper, paper-wedge, box
SCENE      ?= small
SCENE_FILE := data/scenes/$(SCENE).toml
## OUT_DIR=out: the pipeline writes $(OUT_DIR)/<scene>/V<speed>/
OUT_DIR    ?= out
O          := $(OUT_DIR)/$(SCENE)
# The scene's [pipeline] speeds, asked from the one reader of scene files
# (`bin/simulate scene --get`) through a generated makefile: GNU make builds bin/simulate and
# that file first, then reads this Makefile again. Only goals that need the scene's speeds
# read it, so `make`, `make test`, `make clean` or `make help` never build simulate for it
# (those that run simulate, as crosscheck or resume-study, have bin/simulate as a
# prerequisite of their own).
SCENE_MK   := $(B)/scene/$(SCENE).mk
# (the goals given, less NO_SPEED_GOALS: the targets that never read SPEEDS, the files of the
# build (binaries, objects) and those of the tradeoff study (its own scene and speeds); empty:
# no goal needs the speeds. A new target that does not read SPEEDS belongs in the list.)
NO_SPEED_GOALS := all tools tests test test-run deps demo bench bench-% clean help print-compile \
                  tradeoff% test-sanitize sanitize-corpus resume-study% test-faults-mpi crosscheck \
                  check-paraview check-includes test-portable \
                  campaign-closures \
                  $(BIN)/% bin/% bin-asan/% bin-portable/% $(B)/% build/% build-asan/% \
                  build-portable/% $(OUT_DIR)/tradeoff/%
PIPELINE_GOALS := $(filter-out $(NO_SPEED_GOALS),$(GOALS))
ifneq ($(PIPELINE_GOALS),)
-include $(SCENE_MK)
endif
$(SCENE_MK): bin/simulate $(SCENE_FILE)
	@mkdir -p $(@D)
	v=$$(bin/simulate scene --scene $(SCENE_FILE) --get pipeline.speeds) && \
	w=$$(bin/simulate scene --scene $(SCENE_FILE) --get pipeline.warm_from) && \
	printf 'SCENE_SPEEDS := %s\nSCENE_WARM_FROM := %s\n' "$$v" "$$w" > $@
# RESULTS=DIR (e.g. data/results/paper-wedge): fit and draw from committed results of a long
# study instead of running it. The fields come from DIR/V<speed>/fields.h5, checked first
# (schema, and made from this repository's scene file: scripts/results.py); SPEEDS defaults
# to the speeds found there; outputs go to out/<scene>-results/. No rule runs simulate.
## RESULTS=DIR: fit and draw from committed results, e.g. data/results/paper-wedge
ifdef RESULTS
# (one generated file per scene and results folder; remade when the folder or a file in it
# changes)
RESULTS_MK := $(B)/results/$(SCENE)$(subst /,_,$(abspath $(RESULTS))).mk
ifneq ($(PIPELINE_GOALS),)
include $(RESULTS_MK)
endif
$(RESULTS_MK): bin/simulate $(SCENE_FILE) scripts/results.py $(wildcard $(RESULTS) $(RESULTS)/V*/fields.h5)
	@mkdir -p $(@D)
	$(PY) scripts/results.py speeds --results $(RESULTS) --scene $(SCENE_FILE) --simulate bin/simulate --out $@
SPEEDS     ?= $(RESULT_SPEEDS)
O          := $(OUT_DIR)/$(SCENE)-results
endif
## SPEEDS="0.04 0.02": the speeds V (default: the scene's, or those in RESULTS)
SPEEDS     ?= $(SCENE_SPEEDS)
# The launcher of the simulate run stage (MPI: RUN_LAUNCH="scripts/mpirun.sh 4", or under SLURM
# RUN_LAUNCH="srun -n 64"; `make -j` then runs the speeds as separate launches). Empty: a
# plain process. Packing always runs on one process.
## RUN_LAUNCH="scripts/mpirun.sh 4": launcher of simulate run (empty: one process)
RUN_LAUNCH ?=
# Extra options per stage, e.g. RUN_FLAGS="--snapshots 20 --strain 2" for a quick look.
## RUN_FLAGS="--strain 2": a stage's extra options; also PACK_, AVG_, FIT_, PROFILE_FLAGS
PACK_FLAGS ?=
RUN_FLAGS  ?=
AVG_FLAGS  ?=
FIT_FLAGS  ?= --skip-failed
# (solve_profile takes its rows from the scene: analysis.profile_zmin, profile_zmax)
PROFILE_FLAGS ?=
PY := /usr/bin/python3
# `make -j2` runs two multi-threaded tools on two cores: OpenMP's default busy-waiting then
# costs ~10x; passive waiting keeps the oversubscribed pipeline fast (docs/DESIGN.md §13
# "OpenMP waits passively in the pipeline").
export OMP_WAIT_POLICY ?= PASSIVE

FIELDS   := $(foreach v,$(SPEEDS),$(O)/V$(v)/fields.h5)
PROFILES := $(foreach v,$(SPEEDS),$(O)/V$(v)/profile.h5)

$(O)/pack.h5: bin/simulate $(SCENE_FILE)
	@mkdir -p $(@D)
	bin/simulate pack --scene $(SCENE_FILE) --out $@ $(PACK_FLAGS)

ifndef RESULTS
# (the run's log goes beside its samples: the campaign keeps it)
define speed_rules
$(O)/V$(1)/samples.h5: bin/simulate $(O)/pack.h5 $(SCENE_FILE)
	@mkdir -p $$(@D)
	$(RUN_LAUNCH) bin/simulate run --scene $(SCENE_FILE) --init $(O)/pack.h5 --speed $(1) --out $$@ $(RUN_FLAGS) 2> >(tee $(O)/V$(1)/run.log >&2)
$(O)/V$(1)/fields.h5: bin/average $(O)/V$(1)/samples.h5
	bin/average --in $(O)/V$(1)/samples.h5 --out $$@ $(AVG_FLAGS)
endef
else
define speed_rules
$(O)/V$(1)/fields.h5: $(RESULTS)/V$(1)/fields.h5 $(RESULTS_MK)
	@mkdir -p $$(@D)
	cp $$< $$@
endef
endif
$(foreach v,$(SPEEDS),$(eval $(call speed_rules,$(v))))

define profile_rules
$(O)/V$(1)/profile.h5: bin/solve_profile $(O)/V$(1)/fields.h5 $(O)/closures.h5
	bin/solve_profile --fields $(O)/V$(1)/fields.h5 --closures $(O)/closures.h5 --out $$@ --tsv $(O)/V$(1)/profile.tsv $(PROFILE_FLAGS)
endef
$(foreach v,$(SPEEDS),$(eval $(call profile_rules,$(v))))

$(O)/closures.h5: bin/fit $(FIELDS)
	bin/fit --fields $(FIELDS) --out $@ --tsv $(O)/closures.tsv $(FIT_FLAGS)

FIGS := fig2 fig3 fig4 fig5 fig6 fig7 fig8 fig9 fig10 fig11 figA1 figB1 figC1
.PHONY: pipeline figures $(FIGS)
## pipeline: pack, runs, fields, closures and profiles of SCENE at SPEEDS (no figures)
pipeline: $(O)/closures.h5 $(PROFILES)

# The other make files, all part of this one Makefile (no recursive makes), by wildcard in
# name order: first the studies that span the tools (mk/campaign.mk: `make campaign`;
# mk/crosscheck.mk: `make crosscheck`; mk/faults.mk: `make test-sanitize`, `make
# resume-study`; mk/tradeoff.mk: `make tradeoff`), then each area's own targets (benchmarks,
# figures) in <area>/rules.mk. BENCHES collects `make bench` parts.
BENCHES :=
include $(sort $(wildcard mk/*.mk))
include $(sort $(wildcard */rules.mk))

.PHONY: all tools tests test test-run deps demo bench clean help print-compile
## all: the four tools (the default goal; same as tools)
all: tools
## tools: bin/simulate, bin/average, bin/fit, bin/solve_profile
tools: $(addprefix $(BIN)/,$(TOOLS))
## tests: every test binary, bin/test_<area> (built, not run)
tests: $(addprefix $(BIN)/test_,$(TEST_AREAS)) $(MPI_TESTS)

# Installs missing Debian packages (idempotent), then re-reads this Makefile with them.
## deps: install the Debian packages the build needs (scripts/install-deps.sh)
deps:
	@scripts/install-deps.sh

## test: deps, then build and run every test (scripts/run-tests.sh; what CI runs)
test: deps
	@$(MAKE) --no-print-directory -j$$(nproc) tools tests
	@$(MAKE) --no-print-directory test-run
	@$(MAKE) --no-print-directory test-portable
## test-run: run the tests as built, without deps
test-run: tools tests check-includes
	@VANECELL_TEST_MPI=$(BIN)/test_mpi scripts/run-tests.sh $(addprefix $(BIN)/test_,$(TEST_AREAS)) $(if $(MPI_TESTS),tests/mpi/launch.sh $(BIN)/test_mpi_faults)

# simulate's folders include one way (docs/DESIGN.md §5 "Where a change goes").
.PHONY: check-includes
## check-includes: simulate's includes run one way between its folders
check-includes:
	@$(PY) scripts/check_includes.py

# The main command of the front page: the small scene end to end (what it gives:
# docs/results.md "Results of `make demo` (small cell, our data)").
## demo: the small scene end to end: every figure and a table of the fitted laws
demo: deps
	@$(MAKE) --no-print-directory SCENE=small figures
	@$(PY) scripts/summary.py $(OUT_DIR)/small

## bench: every benchmark (BENCHES: bench-average, bench-fit, bench-simulate, ...)
bench: deps
	@$(MAKE) --no-print-directory $(BENCHES)

## clean: remove build/ and bin/ (out/ and committed results stay)
clean:
	rm -rf $(B) $(BIN)

# (the compile command of an object, for scripts that compile one file themselves)
## print-compile: the compile command of an object (simulate/bench/vec_check.sh reads it)
print-compile:
	@echo $(CXX) $(CPPFLAGS) $(CXXFLAGS)

# The list of targets and variables, from the "## NAME: text" comments of every make file
# (NAME with a "=": a variable), targets grouped by the file that defines them. Reads only the
# make files: builds nothing, and with help alone no stamp is written (WRITES_STAMPS).
## help: this list
help:
	@awk 'FNR == 1 { f = FILENAME } \
	  /^## [^:]+: / { l = substr($$0, 4); i = index(l, ": "); n = substr(l, 1, i - 1); x = substr(l, i + 2); \
	    if (index(n, "=")) { v[++nv] = sprintf("  %-28s %s", n, x); next } \
	    if (f != last) { t[++nt] = " " f; last = f } t[++nt] = sprintf("  %-16s %s", n, x) } \
	  END { print "make TARGET [VAR=VALUE ...], targets by the file that defines them:"; \
	    for (k = 1; k <= nt; ++k) print t[k]; print ""; print "Variables:"; \
	    for (k = 1; k <= nv; ++k) print v[k] }' $(filter Makefile %.mk,$(MAKEFILE_LIST))

-include $(shell find $(B) -name '*.d' 2>/dev/null)
