# vanecell — one non-recursive Makefile: tools, tests, benchmarks and the pipeline.
# `make` builds bin/*; `make demo` runs the small scene end to end; `make test` runs every test.
.DELETE_ON_ERROR:
.SUFFIXES:
SHELL := /bin/bash
.DEFAULT_GOAL := all

CXX      ?= g++
OPT      ?= -O3 -march=native
HDF5_CFLAGS := $(shell pkg-config --cflags hdf5 2>/dev/null)
HDF5_LIBS   := $(shell pkg-config --libs hdf5 2>/dev/null)
CPPFLAGS := -I. -Icommon -isystem /usr/include/eigen3 $(HDF5_CFLAGS)
CXXFLAGS := -std=c++17 $(OPT) -fno-math-errno -g -fopenmp -Wall -Wextra -MMD -MP
LDFLAGS  := -fopenmp
LDLIBS   := $(HDF5_LIBS) -lgsl -lgslcblas -lm

B := build
TOOLS := simulate average fit solve_profile
AREAS := common $(TOOLS)

# Library sources of an area: every .cpp of its folder but main.cpp.
lib_srcs = $(filter-out $(1)/main.cpp,$(wildcard $(1)/*.cpp))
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
bin/$(1): $(B)/$(1)/main.o $(foreach l,$(LIBS_$(1)),$(B)/lib$(l).a)
	@mkdir -p $$(@D)
	$$(CXX) $$(LDFLAGS) -o $$@ $$^ $$(LDLIBS)
endef
$(foreach t,$(TOOLS),$(eval $(call tool_rules,$(t))))

# Tests: one Catch2 binary per area, built from tests/<area>/*.cpp.
TEST_AREAS := $(foreach a,$(AREAS) extremes pipeline,$(if $(wildcard tests/$(a)/*.cpp),$(a)))
define test_rules
bin/test_$(1): $(B)/tests/catch_main.o $(patsubst %.cpp,$(B)/%.o,$(wildcard tests/$(1)/*.cpp)) \
               $(foreach l,$(LIBS_$(1)),$(B)/lib$(l).a)
	@mkdir -p $$(@D)
	$$(CXX) $$(LDFLAGS) -o $$@ $$^ $$(LDLIBS)
endef
$(foreach a,$(TEST_AREAS),$(eval $(call test_rules,$(a))))

# The git version goes into provenance; the stamp changes only when the version does.
# The version of the tools is the last commit that touched their code (plus -dirty for
# uncommitted code changes): a commit of data, docs or tests does not make every result stale.
CODE_DIRS   := common simulate average fit solve_profile
GIT_VERSION := $(or $(shell git log -1 --format=%h -- $(CODE_DIRS) 2>/dev/null),unknown)$(shell git diff --quiet HEAD -- $(CODE_DIRS) 2>/dev/null || echo -dirty)
# (Written while the Makefile is read, and only when the version differs, so that nothing is
# remade when it has not changed: a FORCE rule here would relink every tool on every make.)
$(shell mkdir -p $(B) && { [ "$$(cat $(B)/git_version.txt 2>/dev/null)" = "$(GIT_VERSION)" ] || echo "$(GIT_VERSION)" > $(B)/git_version.txt; })
$(B)/common/provenance.o: $(B)/git_version.txt
$(B)/common/provenance.o: CPPFLAGS += -DVANECELL_GIT_VERSION='"$(GIT_VERSION)"'
# Black-box tests find the tools here.
$(B)/tests/%.o: CPPFLAGS += -DVANECELL_BIN_DIR='"$(abspath bin)"' -DVANECELL_ROOT='"$(abspath .)"'

$(B)/%.o: %.cpp
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c -o $@ $<

# ---------------------------------------------------------------------------------------------
# The pipeline (SPEC sections 1 and 7): pack -> per speed samples -> fields -> closures ->
# profiles -> figures. SCENE selects data/scenes/$(SCENE).toml, SPEEDS defaults to the scene's
# [pipeline] speeds. Every file depends on the tool that makes it, its inputs and the scene,
# so `make -j` reruns exactly what is stale; each rule echoes the tool command it runs.
SCENE      ?= small
SCENE_FILE := data/scenes/$(SCENE).toml
OUT_DIR    ?= out
O          := $(OUT_DIR)/$(SCENE)
scene_speeds = $(shell sed -n '/^\[pipeline\]/,/^\[/{s/^speeds *= *\[\(.*\)\].*/\1/p}' $(SCENE_FILE) 2>/dev/null | tr ',' ' ')
SPEEDS     ?= $(strip $(scene_speeds))
# Extra options per stage, e.g. RUN_FLAGS="--snapshots 20 --strain 2" for a quick look.
PACK_FLAGS ?=
RUN_FLAGS  ?=
AVG_FLAGS  ?=
FIT_FLAGS  ?= --skip-failed
# The small cell's gap holds 5 bins of which 2-3 are sheared: its T(r) is taken over the
# whole body of the bed (z from 2 d to 9 d) instead of the single row at depth Hm.
PROFILE_FLAGS_small := --zmin 2 --zmax 9
PROFILE_FLAGS ?= $(PROFILE_FLAGS_$(SCENE))
PY := /usr/bin/python3
# `make -j2` runs two multi-threaded tools on two cores: OpenMP's default busy-waiting then
# costs ~10x; passive waiting keeps the oversubscribed pipeline fast (measured: README).
export OMP_WAIT_POLICY ?= PASSIVE

FIELDS   := $(foreach v,$(SPEEDS),$(O)/V$(v)/fields.h5)
PROFILES := $(foreach v,$(SPEEDS),$(O)/V$(v)/profile.h5)

$(O)/pack.h5: bin/simulate $(SCENE_FILE)
	@mkdir -p $(@D)
	bin/simulate pack --scene $(SCENE_FILE) --out $@ $(PACK_FLAGS)

define speed_rules
$(O)/V$(1)/samples.h5: bin/simulate $(O)/pack.h5 $(SCENE_FILE)
	@mkdir -p $$(@D)
	bin/simulate run --scene $(SCENE_FILE) --init $(O)/pack.h5 --speed $(1) --out $$@ $(RUN_FLAGS)
$(O)/V$(1)/fields.h5: bin/average $(O)/V$(1)/samples.h5
	bin/average --in $(O)/V$(1)/samples.h5 --out $$@ $(AVG_FLAGS)
$(O)/V$(1)/profile.h5: bin/solve_profile $(O)/V$(1)/fields.h5 $(O)/closures.h5
	bin/solve_profile --fields $(O)/V$(1)/fields.h5 --closures $(O)/closures.h5 --out $$@ --tsv $(O)/V$(1)/profile.tsv $(PROFILE_FLAGS)
endef
$(foreach v,$(SPEEDS),$(eval $(call speed_rules,$(v))))

$(O)/closures.h5: bin/fit $(FIELDS)
	bin/fit --fields $(FIELDS) --out $@ --tsv $(O)/closures.tsv $(FIT_FLAGS)

FIGS := fig2 fig3 fig4 fig5 fig6 fig7 fig8 fig9 fig10 fig11 figA1 figB1 figC1
.PHONY: pipeline figures $(FIGS)
pipeline: $(O)/closures.h5 $(PROFILES)

# ---------------------------------------------------------------------------------------------
# Speed against accuracy (SPEC section 8, issue 8): the small cell with each knob moved off its
# default, one at a time, for several seeds. `make -j2 tradeoff` (about 80 min on 2 cores, see
# README); runs in out/tradeoff/<knob>/<value>/V<speed>/s<seed>/, the study in
# out/tradeoff/tradeoff.{tsv,md,png,svg}.
#
# Every run follows the same schedule in physical time (spin-up of TRADE_SPINUP blocks of
# 10 d/(Omega Ri), then a window of TRADE_WINDOW tip times d/(Omega Ri)), so its cost measures
# the knob and not when the steady-state test happened to fire. One thread per run: with -j2
# two run side by side and their wall times compare.
TRADE        := $(OUT_DIR)/tradeoff
TRADE_SCENE  := data/scenes/small.toml
TRADE_SPEEDS ?= 0.08
TRADE_SEEDS  ?= 1 2 3
TRADE_SPINUP ?= 6
TRADE_WINDOW ?= 40
TRADE_SNAPS  := 196
TRADE_STRIDE := 5
TRADE_RUN     = --snapshots $(TRADE_SNAPS) --spinup-blocks $(TRADE_SPINUP) --window $(TRADE_WINDOW) --quiet --run.threads 1
# knob:value:scene option. The default setting (Y 2e7, f 0.2, 2 of 6 blades, gap 10 d,
# skin 0.2 d) is $(TRADE)/default/0, shared by every knob (Ri = 8 d, so Ro = 8 + gap).
# kappa = 1.69 (Pm/Y)^(1/3) with Pm = 0.6 rho g Hm: Y 3.4e8 -> 0.010, 1.5e8 -> 0.013,
# 2e7 -> 0.026, 5e6 -> 0.041, 2.7e6 -> 0.050, 1e6 -> 0.070, 3.4e5 -> 0.100.
TRADE_SIM := default:0: \
  young:3.4e5:--material.young=3.4e5 young:1e6:--material.young=1e6 \
  young:2.7e6:--material.young=2.7e6 young:5e6:--material.young=5e6 \
  young:1.5e8:--material.young=1.5e8 young:3.4e8:--material.young=3.4e8 \
  dt_fraction:0.05:--run.dt_fraction=0.05 dt_fraction:0.1:--run.dt_fraction=0.1 \
  dt_fraction:0.4:--run.dt_fraction=0.4 \
  wedge_blades:1:--geometry.wedge_blades=1 wedge_blades:3:--geometry.wedge_blades=3 \
  wedge_blades:6:--geometry.wedge_blades=6 \
  gap:6:--geometry.Ro=14 gap:16:--geometry.Ro=24 gap:30:--geometry.Ro=38 \
  skin:0.05:--run.skin=0.05 skin:0.1:--run.skin=0.1 skin:0.4:--run.skin=0.4 \
  preset:1:--geometry.wedge_blades=1,--run.dt_fraction=0.4 \
  preset:2:--run.dt_fraction=0.4,--material.young=1.5e8
# preset: the README's recommended "quick look" (1) and "production" (2) settings together,
# against Y = 3.4e8 (the knobs' joint effect; options separated by commas)
# knobs that do not change the packing start from the default's pack of the same seed (so the
# soft Y = 2.7e6 is not refused while being poured: docs/LIMITS.md)
TRADE_SHARED := young dt_fraction skin
# averaging-only knobs reuse the default run: bins (integer multiples of 1 d, so a 1 d
# reference can be re-binned onto them) and snapshots (196 written, strides of them)
TRADE_AVG := bin:1:--bin=1 bin:3:--bin=3 bin:4:--bin=4 \
  snapshots:10:--stride=20 snapshots:20:--stride=10 snapshots:98:--stride=2 snapshots:196:--stride=1
w_ = $(word $(2),$(subst :, ,$(1)))
trade_dir = $(TRADE)/$(call w_,$(1),1)/$(call w_,$(1),2)
comma := ,
trade_opt = $(subst $(comma), ,$(subst =, ,$(call w_,$(1),3)))
trade_pack = $(if $(filter $(call w_,$(1),1),$(TRADE_SHARED)),$(TRADE)/default/0,$(call trade_dir,$(1)))/s$(2)/pack.h5
# the one-line error of a refused run is kept as failed.txt (a finding, not a build error)
define trade_sim_rules
$(call trade_dir,$(1))/s$(2)/pack.h5: bin/simulate $(TRADE_SCENE)
	@mkdir -p $$(@D)
	TIMEFORMAT=%R; { time bin/simulate pack --scene $(TRADE_SCENE) $(call trade_opt,$(1)) --run.seed $(2) --run.threads 1 --quiet --out $$@ ; } 2> $$(@D)/pack.time
$(foreach V,$(TRADE_SPEEDS),
$(call trade_dir,$(1))/V$(V)/s$(2)/done: bin/simulate bin/average $(TRADE_SCENE) $(call trade_pack,$(1),$(2))
	@mkdir -p $$(@D) && rm -f $$(@D)/failed.txt
	if bin/simulate run --scene $(TRADE_SCENE) $(call trade_opt,$(1)) --run.seed $(2) --init $(call trade_pack,$(1),$(2)) \
	     --speed $(V) $$(TRADE_RUN) --out $$(@D)/samples.h5 2> $$(@D)/simulate.log; then \
	  bin/average --quiet --in $$(@D)/samples.h5 --stride $(TRADE_STRIDE) --out $$(@D)/fields.h5; \
	else grep -m1 error $$(@D)/simulate.log > $$(@D)/failed.txt; cat $$(@D)/failed.txt; fi
	touch $$@
)
endef
define trade_avg_rules
$(foreach V,$(TRADE_SPEEDS),
$(call trade_dir,$(1))/V$(V)/s$(2)/done: bin/average $(TRADE)/default/0/V$(V)/s$(2)/done
	@mkdir -p $$(@D) && rm -f $$(@D)/failed.txt
	if [ -e $(TRADE)/default/0/V$(V)/s$(2)/failed.txt ]; then cp $(TRADE)/default/0/V$(V)/s$(2)/failed.txt $$(@D); else \
	  bin/average --quiet --in $(TRADE)/default/0/V$(V)/s$(2)/samples.h5 $(if $(filter snapshots,$(call w_,$(1),1)),,--stride $(TRADE_STRIDE)) \
	    $(call trade_opt,$(1)) --out $$(@D)/fields.h5; fi
	touch $$@
)
endef
# the closures of one setting and seed, fitted over all its speeds
define trade_fit_rules
$(call trade_dir,$(1))/s$(2)/closures.tsv: bin/fit $(foreach V,$(TRADE_SPEEDS),$(call trade_dir,$(1))/V$(V)/s$(2)/done)
	@mkdir -p $$(@D)
	F=; for f in $(foreach V,$(TRADE_SPEEDS),$(call trade_dir,$(1))/V$(V)/s$(2)/fields.h5); do [ -e $$$$f ] && F="$$$$F --fields $$$$f"; done; \
	if [ -n "$$$$F" ]; then bin/fit $$$$F --skip-failed --out $$(@D)/closures.h5 --tsv $$@.tmp 2> $$(@D)/fit.log \
	  && mv $$@.tmp $$@ || echo "# failed	all	$$$$(grep -m1 error $$(@D)/fit.log)" > $$@; \
	else echo "# failed	all	no run" > $$@; fi
endef
$(foreach k,$(TRADE_SIM),$(foreach s,$(TRADE_SEEDS),$(eval $(call trade_sim_rules,$(k),$(s)))))
$(foreach k,$(TRADE_AVG),$(foreach s,$(TRADE_SEEDS),$(eval $(call trade_avg_rules,$(k),$(s)))))
$(foreach k,$(TRADE_SIM) $(TRADE_AVG),$(foreach s,$(TRADE_SEEDS),$(eval $(call trade_fit_rules,$(k),$(s)))))
# seed-major, so that an interrupted study has every knob for the first seeds
TRADE_ALL := $(foreach s,$(TRADE_SEEDS),$(foreach k,$(TRADE_SIM) $(TRADE_AVG),$(call trade_dir,$(k))/s$(s)/closures.tsv))

.PHONY: tradeoff
tradeoff: deps
	@$(MAKE) --no-print-directory $(TRADE)/tradeoff.md
$(TRADE)/tradeoff.md: scripts/tradeoff.py $(TRADE_ALL)
	$(PY) scripts/tradeoff.py $(TRADE) $(TRADE_SCENE)

# Each area may add its own targets (benchmarks, data rules) in <area>/rules.mk; they are
# part of this one Makefile, not recursive makes. BENCHES collects `make bench` parts.
BENCHES :=
-include $(wildcard */rules.mk)

.PHONY: all tools tests test test-run deps demo bench clean FORCE
FORCE:
all: tools
tools: $(addprefix bin/,$(TOOLS))
tests: $(addprefix bin/test_,$(TEST_AREAS))

# Installs missing Debian packages (idempotent), then re-reads this Makefile with them.
deps:
	@scripts/install-deps.sh

test: deps
	@$(MAKE) --no-print-directory -j$$(nproc) tools tests
	@$(MAKE) --no-print-directory test-run
test-run: tools tests
	@scripts/run-tests.sh $(addprefix bin/test_,$(TEST_AREAS))

# The README's main command: the small scene end to end, figures and a table of fitted laws.
demo: deps
	@$(MAKE) --no-print-directory SCENE=small figures
	@$(PY) scripts/summary.py $(OUT_DIR)/small

bench: deps
	@$(MAKE) --no-print-directory $(BENCHES)

clean:
	rm -rf $(B) bin

-include $(shell find $(B) -name '*.d' 2>/dev/null)
