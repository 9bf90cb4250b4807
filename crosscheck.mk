# `make crosscheck` (#15): the small vane cell, whole, run by simulate and by LIGGGHTS from one
# pack, both averaged by average, compared with their standard errors (scripts/crosscheck.py;
# table in out/crosscheck/table.tsv). Installs liggghts and openmpi-bin if missing.
CROSSCHECK_FLAGS ?=
.PHONY: crosscheck
crosscheck: tools
	@scripts/install-deps.sh liggghts openmpi-bin
	$(PY) scripts/crosscheck.py --out $(OUT_DIR)/crosscheck $(CROSSCHECK_FLAGS)
