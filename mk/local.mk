# The local rheology of the shear box and the chute (docs/shear.md "The study", docs/chute.md):
# conditions phi:gamma_dot, each a packed and sheared box averaged whole and in layers, fitted
# together, and chute angles, each a layer flowing on its base averaged in height; its small
# results are committed under LOCAL_RESULTS, and its figures drawn from them without
# simulation (local-figures).
LOCAL_CONDITIONS ?= 0.50:10 0.54:10 0.55:10 0.55:20 0.57:10 0.59:10 0.60:10 0.61:10 0.61:2.5 \
                    0.62:10 0.62:2.5 0.625:10
LOCAL_ANGLES     ?= 20 22 24 26
LOCAL_RESULTS    ?= data/results/local
## LOCAL_CONDITIONS="0.50:10 ...": the shear conditions (phi:gamma_dot / s-1) of local-rheology
## LOCAL_ANGLES="20 22 24 26": the chute angles / degrees of local-rheology
.PHONY: local-rheology local-figures
## local-rheology: shear boxes at LOCAL_CONDITIONS, chutes at LOCAL_ANGLES: into LOCAL_RESULTS
local-rheology: deps tools
	@scripts/local_rheology.sh $(OUT_DIR)/local $(LOCAL_RESULTS) "$(LOCAL_CONDITIONS)" "$(LOCAL_ANGLES)"
	@$(MAKE) --no-print-directory local-figures
## local-figures: the local rheology against the vane's, from committed results only
local-figures:
	@$(PY) scripts/local_figures.py --local $(LOCAL_RESULTS) --vane data/results/paper-wedge \
	  --out docs/figures/local
