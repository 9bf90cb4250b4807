# Figures of the paper from our own data. `make fig5 SCENE=small`, `make figures`.
FIGDIR   := $(O)/figures
FIG_DEPS := figures/figures.py bin/fit $(O)/closures.h5 $(PROFILES)
FAST_V   := $(lastword $(SPEEDS))

$(FIGDIR)/%.png: $(FIG_DEPS)
	@mkdir -p $(@D)
	$(PY) figures/figures.py $* --data $(O) --out $(FIGDIR) $(FIG_ARGS)

# Fig. C.1: the fastest speed averaged again with 1.2 d bins.
ifndef RESULTS
$(O)/bin1.2/V$(FAST_V)/fields.h5: bin/average $(O)/V$(FAST_V)/samples.h5
	@mkdir -p $(@D)
	bin/average --in $(O)/V$(FAST_V)/samples.h5 --bin 1.2 --out $@ $(AVG_FLAGS)
else
$(O)/bin1.2/V$(FAST_V)/fields.h5: $(RESULTS)/V$(FAST_V)/fields_bin1.2.h5 $(O)/V$(FAST_V)/fields.h5
	@mkdir -p $(@D)
	cp $< $@
endif
$(FIGDIR)/figC1.png: figures/figures.py $(O)/V$(FAST_V)/fields.h5 $(O)/bin1.2/V$(FAST_V)/fields.h5
	@mkdir -p $(@D)
	$(PY) figures/figures.py figC1 --data $(O) --variant $(O)/bin1.2 --out $(FIGDIR)

# Fig. B.1: the fastest speed with a ten times stiffer material (kappa / 10^(1/3)), at the
# default time step (a scene's larger one, as the paper wedge's, was checked on its own
# material only).
STIFF := $(O)/young2e8
STIFF_SET := material.young=2e8 run.dt_fraction=0.2
STIFF_FLAGS := $(foreach kv,$(STIFF_SET),--$(firstword $(subst =, ,$(kv))) $(lastword $(subst =, ,$(kv))))
ifdef RESULTS
# from committed results only where the study kept the stiff run (`make campaign-stiff`),
# checked like the others: the repository's scene with the stiffer material and its step
$(STIFF)/V$(FAST_V)/fields.h5: $(RESULTS)/young2e8/V$(FAST_V)/fields.h5 bin/simulate scripts/results.py
	$(PY) scripts/results.py check --results $(RESULTS)/young2e8 --scene $(SCENE_FILE) --simulate bin/simulate --speeds $(FAST_V) --set $(STIFF_SET) >/dev/null
	@mkdir -p $(@D)
	cp $< $@
ifeq ($(FAST_V),)
else ifeq ($(wildcard $(RESULTS)/young2e8/V$(FAST_V)/fields.h5),)
FIGS := $(filter-out figB1,$(FIGS))
$(info figures: no $(RESULTS)/young2e8/V$(FAST_V)/fields.h5, so Fig. B.1 is not drawn)
endif
else
$(STIFF)/pack.h5: bin/simulate $(SCENE_FILE)
	@mkdir -p $(@D)
	bin/simulate pack --scene $(SCENE_FILE) $(STIFF_FLAGS) --out $@ $(PACK_FLAGS)
$(STIFF)/V$(FAST_V)/samples.h5: bin/simulate $(STIFF)/pack.h5
	@mkdir -p $(@D)
	bin/simulate run --scene $(SCENE_FILE) $(STIFF_FLAGS) --init $(STIFF)/pack.h5 --speed $(FAST_V) --out $@ $(RUN_FLAGS) 2> >(tee $(@D)/run.log >&2)
$(STIFF)/V$(FAST_V)/fields.h5: bin/average $(STIFF)/V$(FAST_V)/samples.h5
	bin/average --in $(STIFF)/V$(FAST_V)/samples.h5 --out $@ $(AVG_FLAGS)
endif
# fit's A/r^2 (and what else one speed determines) of the stiff run, for the figure
$(STIFF)/closures.h5: bin/fit $(STIFF)/V$(FAST_V)/fields.h5
	bin/fit --fields $(STIFF)/V$(FAST_V)/fields.h5 --out $@ --tsv $(STIFF)/closures.tsv --skip-failed $(filter-out --skip-failed,$(FIT_FLAGS)) 2>$(STIFF)/fit.log
$(FIGDIR)/figB1.png: figures/figures.py $(O)/closures.h5 $(O)/V$(FAST_V)/fields.h5 $(STIFF)/V$(FAST_V)/fields.h5 $(STIFF)/closures.h5
	@mkdir -p $(@D)
	$(PY) figures/figures.py figB1 --data $(O) --variant $(STIFF) --out $(FIGDIR)

# The dense closures (Figs. 6, 7, 9, 10): speeds sampled over a tip-layer strain of 100 instead of
# 10, so that bins out to Ri + ~7 d pass the paper's strain criterion (the strain falls ~2x per
# 2 d away from the tip), at the scene's time step. Run and kept by `make campaign-dense` in
# $(RESULTS)/strain100/V<speed>/ (mk/campaign.mk); where any was kept, their points (each speed its own marker) and their
# joint fit are drawn beside the main set's.
DENSE := $(O)/strain100
DENSE_STRAIN := 100
DENSE_FIG :=
DENSE_ARG :=
ifdef RESULTS
DENSE_SPEEDS := $(patsubst $(RESULTS)/strain100/V%/fields.h5,%,$(wildcard $(RESULTS)/strain100/V*/fields.h5))
ifneq ($(DENSE_SPEEDS),)
# (one check of the whole folder: scene, time step and strain of every speed kept there)
$(DENSE)/checked: $(wildcard $(RESULTS)/strain100/V*/fields.h5 $(RESULTS)/strain100/V*/run.h5) bin/simulate scripts/results.py
	@mkdir -p $(@D)
	$(PY) scripts/results.py check --results $(RESULTS)/strain100 --scene $(SCENE_FILE) --simulate bin/simulate --strain $(DENSE_STRAIN) > $@
$(DENSE)/V%/fields.h5: $(RESULTS)/strain100/V%/fields.h5 $(DENSE)/checked
	@mkdir -p $(@D)
	cp $< $@
$(DENSE)/closures.h5: bin/fit $(foreach v,$(DENSE_SPEEDS),$(DENSE)/V$(v)/fields.h5)
	bin/fit --fields $(foreach v,$(DENSE_SPEEDS),$(DENSE)/V$(v)/fields.h5) --out $@ --tsv $(DENSE)/closures.tsv --skip-failed $(filter-out --skip-failed,$(FIT_FLAGS)) 2>$(DENSE)/fit.log
DENSE_FIG := $(DENSE)/closures.h5
DENSE_ARG := --variant $(DENSE)
endif
endif
DENSE_FIGS := $(foreach f,fig6 fig7 fig9 fig10,$(FIGDIR)/$(f).png)
$(DENSE_FIGS): $(DENSE_FIG)
$(DENSE_FIGS): FIG_ARGS := $(DENSE_ARG)

## figN: one figure from our data: fig2 to fig11, figA1, figB1, figC1 (e.g. make fig5)
$(FIGS): %: $(FIGDIR)/%.png
## figures: every figure of SCENE in out/<scene>/figures/ (RESULTS: from committed runs)
figures: $(FIGS)
