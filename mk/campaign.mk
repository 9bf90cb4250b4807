# The long study of a scene at the paper's scale, one command: `make campaign SCENE=paper-wedge`
# runs every speed of SPEEDS from one pack, in order from fast to slow: the fastest from the
# pack, each slower one warm-started from the steady state of the one before (its velocities
# scaled by the speed ratio, `simulate run --warm-start`; the steady-state test still decides
# when it samples) where that one is at most the scene's pipeline.warm_from (a faster, dilated
# bed starts the slower speed from the pack instead), each checkpointed. Interrupted, the same
# command continues where it stopped (a finished speed's samples are kept; a running one
# resumes from its checkpoint).
# Each finished speed's small results (fields at 2 d and 1.2 d bins, the run's monitor and
# attributes, its log; no particle data) are kept under $(RESULTS_OUT)/V<speed>/ for a commit,
# so that `make figures RESULTS=$(RESULTS_OUT)` fits and draws without the simulations
# (Makefile, scripts/results.py). docs/campaign.md.
RESULTS_OUT ?= data/results/$(SCENE)
## RESULTS_OUT=DIR: where make campaign keeps results (data/results/$(SCENE))
## CAMPAIGN_WARM=0: start every speed of make campaign from the pack (cold)
CAMPAIGN_WARM ?= 1
## CAMPAIGN_WARM_FROM=V: the fastest speed a warm start starts from (scene's pipeline.warm_from)
CAMPAIGN_WARM_FROM ?= $(SCENE_WARM_FROM)
CAMPAIGN_SPEEDS := $(shell printf '%s\n' $(SPEEDS) | sort -gr)
# the speed the k-th of CAMPAIGN_SPEEDS starts from: the one before it where warm starts are on
# and that one is at most CAMPAIGN_WARM_FROM (0 or empty: any); empty: the pack
campaign_from = $(if $(filter 1,$(CAMPAIGN_WARM)),$(if $(filter 1,$(1)),,$(call warm_source,$(word $(shell expr $(1) - 1),$(CAMPAIGN_SPEEDS)))))
warm_source = $(if $(shell awk 'BEGIN { w = "$(CAMPAIGN_WARM_FROM)" + 0; if (w == 0 || $(1) <= w) print 1 }'),$(1))
C := $(O)/campaign
.PHONY: campaign campaign-stiff campaign-dense
ifndef RESULTS
## campaign: run SCENE at SPEEDS fast to slow, warm-started, and keep results under RESULTS_OUT
campaign: $(foreach v,$(CAMPAIGN_SPEEDS),$(RESULTS_OUT)/V$(v)/fields.h5)
# speed $(1), started from $(2): the faster speed's samples (warm) or empty (the pack)
define campaign_rules
$(C)/V$(1)/samples.h5: bin/simulate $(SCENE_FILE) $(if $(2),$(C)/V$(2)/samples.h5,$(O)/pack.h5)
	@mkdir -p $$(@D)
	$(RUN_LAUNCH) bin/simulate run --scene $(SCENE_FILE) --speed $(1) $(if $(2),--init $(C)/V$(2)/samples.h5 --warm-start,--init $(O)/pack.h5) --checkpoint $$(@D)/ck.h5 --resume --out $$@ $(RUN_FLAGS) 2> >(tee -a $$(@D)/run.log >&2)
endef
$(foreach k,$(shell seq 1 $(words $(CAMPAIGN_SPEEDS))),$(eval $(call campaign_rules,$(word $(k),$(CAMPAIGN_SPEEDS)),$(call campaign_from,$(k)))))
.PRECIOUS: $(C)/V%/samples.h5 $(C)/V%/fields.h5 $(C)/V%/fields_bin1.2.h5
$(C)/V%/fields.h5: bin/average $(C)/V%/samples.h5
	bin/average --in $(C)/V$*/samples.h5 --out $@ $(AVG_FLAGS)
$(C)/V%/fields_bin1.2.h5: bin/average $(C)/V%/samples.h5
	bin/average --in $(C)/V$*/samples.h5 --bin 1.2 --out $@ $(AVG_FLAGS)
$(RESULTS_OUT)/V%/fields.h5: scripts/results.py $(C)/V%/fields.h5 $(C)/V%/fields_bin1.2.h5
	$(PY) scripts/results.py keep --samples $(C)/V$*/samples.h5 --fields $(C)/V$*/fields.h5 --fields-bin $(C)/V$*/fields_bin1.2.h5 --log $(C)/V$*/run.log --out $(@D)
# A variant of the fastest speed, kept the same way under $(RESULTS_OUT)/<folder>/ by
# `make campaign-<name>` (its pack and run made elsewhere): $(1) the folder, $(2) the name.
define keep_variant
campaign-$(2): $(RESULTS_OUT)/$(1)/V$$(lastword $$(SPEEDS))/fields.h5
$(RESULTS_OUT)/$(1)/V%/fields.h5: scripts/results.py $(O)/$(1)/V%/fields.h5
	$$(PY) scripts/results.py keep --samples $(O)/$(1)/V$$*/samples.h5 --fields $(O)/$(1)/V$$*/fields.h5 --log $(O)/$(1)/V$$*/run.log --out $$(@D)
endef
# Fig. B.1's variant: a ten times stiffer material (its pack and run are figures/rules.mk's).
## campaign-stiff: keep the fastest speed run on a ten times stiffer material (Fig. B.1)
$(eval $(call keep_variant,young2e8,stiff))
# The dense variant (Figs. 6, 7, 9; figures/rules.mk): every speed of SPEEDS sampled over a
# tip-layer strain of 100 at the scene's time step, from the same pack (its runs below,
# checkpointed: rerun after an interruption and it continues).
## campaign-dense: keep SPEEDS sampled over a tip strain of 100 (Figs. 6, 7, 9; dense fits)
campaign-dense: $(foreach v,$(SPEEDS),$(RESULTS_OUT)/strain100/V$(v)/fields.h5)
$(RESULTS_OUT)/strain100/V%/fields.h5: scripts/results.py $(O)/strain100/V%/fields.h5 $(O)/strain100/V%/fields_bin1.2.h5
	$(PY) scripts/results.py keep --samples $(O)/strain100/V$*/samples.h5 --fields $(O)/strain100/V$*/fields.h5 --fields-bin $(O)/strain100/V$*/fields_bin1.2.h5 --log $(O)/strain100/V$*/run.log --out $(@D)
.PRECIOUS: $(O)/strain100/V%/samples.h5 $(O)/strain100/V%/fields_bin1.2.h5
$(O)/strain100/V%/samples.h5: bin/simulate $(O)/pack.h5 $(SCENE_FILE)
	@mkdir -p $(@D)
	$(RUN_LAUNCH) bin/simulate run --scene $(SCENE_FILE) --init $(O)/pack.h5 --speed $* --strain 100 --checkpoint $(@D)/ck.h5 --resume --out $@ $(RUN_FLAGS) 2> >(tee -a $(@D)/run.log >&2)
$(O)/strain100/V%/fields_bin1.2.h5: bin/average $(O)/strain100/V%/samples.h5
	bin/average --in $(O)/strain100/V$*/samples.h5 --bin 1.2 --out $@ $(AVG_FLAGS)
$(O)/strain100/V%/fields.h5: bin/average $(O)/strain100/V%/samples.h5
	bin/average --in $(O)/strain100/V$*/samples.h5 --out $@ $(AVG_FLAGS)
else
campaign campaign-stiff campaign-dense:
	@echo "campaign: runs simulations; not with RESULTS=" >&2; exit 1
endif

# The closures and profiles of the kept sets, written into them for a commit (what `make
# figures RESULTS=...` fits, kept so that they can be read and checked without running
# anything): the main set and the dense set.
.PHONY: campaign-closures
## campaign-closures: fit the kept sets of RESULTS_OUT and keep closures.h5/.tsv and profiles
campaign-closures: bin/simulate bin/fit bin/solve_profile scripts/results.py
	$(PY) scripts/results.py closures --results $(RESULTS_OUT) --scene $(SCENE_FILE) --simulate bin/simulate --fit bin/fit --solve-profile bin/solve_profile
	if [ -d $(RESULTS_OUT)/strain100 ]; then $(PY) scripts/results.py closures --results $(RESULTS_OUT)/strain100 --scene $(SCENE_FILE) --simulate bin/simulate --fit bin/fit --solve-profile bin/solve_profile --strain 100; fi
