# hinfgen: every target creates .venv itself and installs the package into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
HINFGEN := $(VENV)/bin/hinfgen
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast bench check-generated regenerate sil lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,mujoco,campaign]'
	touch $(STAMP)

# The committed controllers in generated/ and how they are made (check-generated compares).
# (the PUMA 560 carries its drives' armature: the Table 2 design's sample-time limit is 49 ms, so Table 2 at 1 ms)
GENERATED := rm10 puma560
GEN_ARGS  := --target ds1103
GEN_ARGS_rm10 :=
GEN_ARGS_puma560 :=

demo: $(STAMP)
	$(HINFGEN) model rm10
	$(HINFGEN) gains rm10
	$(HINFGEN) generate rm10 $(GEN_ARGS) --out build/demo/rm10
	$(MAKE) -s -C build/demo/rm10
	@echo "controller library: build/demo/rm10/librm10_hinf.a ($$(wc -c < build/demo/rm10/librm10_hinf.a) bytes)"
	$(HINFGEN) simulate rm10 --law pid --law pd --law ct --out build/demo/results
	@echo "plots of the paper's experiment: build/demo/results/*.png (summary: build/demo/results/summary.md)"
	$(HINFGEN) simulate rm10 --paper --out build/demo/paper
	@echo "section 5 as run (diagonal-model controller, drive friction and dead zones): build/demo/paper/summary.md"

regenerate: $(STAMP)
	$(foreach robot,$(GENERATED),$(HINFGEN) generate $(robot) $(GEN_ARGS) $(GEN_ARGS_$(robot)) --out generated/$(robot) &&) true

# A failing generate shows its own message (stderr) and stops; a difference is shown (file and
# the first differing lines) before the target fails.
check-generated: $(STAMP)
	@rm -rf build/check-generated
	@$(foreach robot,$(GENERATED),$(HINFGEN) generate $(robot) $(GEN_ARGS) $(GEN_ARGS_$(robot)) \
	  --out build/check-generated/$(robot) >/dev/null || \
	  { echo "check-generated: 'hinfgen generate $(robot)' failed (its message is above)" >&2; exit 1; }; \
	  if ! diff -r generated/$(robot) build/check-generated/$(robot) > build/check-generated/$(robot).diff; then \
	    head -40 build/check-generated/$(robot).diff; \
	    echo "generated/$(robot) is stale ($$(grep -c '^[<>]' build/check-generated/$(robot).diff) lines differ;" \
	         "full diff: build/check-generated/$(robot).diff): run 'make regenerate'" >&2; exit 1; \
	  fi;) true
	@echo "generated/ matches the templates"

test: $(STAMP) check-generated
	$(PY) -m pytest -q --durations=15 tests

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow" -x tests

BENCH_STAMP := $(VENV)/.installed-bench

$(BENCH_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,mujoco,campaign,bench]'
	touch $(BENCH_STAMP)

bench: $(BENCH_STAMP)
	$(PY) -m hinfgen.bench
	$(PY) -m hinfgen.bench.identification
	$(PY) -m hinfgen.bench.cli_startup
	$(PY) -m hinfgen.bench.campaign
	$(PY) -m hinfgen.bench.cortexm

LINT_STAMP := $(VENV)/.installed-lint

$(LINT_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[lint]'
	touch $(LINT_STAMP)

# ruff (rules and format in pyproject.toml's [tool.ruff]) and mypy ([tool.mypy]) on hinfgen/
lint: $(LINT_STAMP)
	$(VENV)/bin/ruff check hinfgen
	$(VENV)/bin/ruff format --check hinfgen
	$(VENV)/bin/mypy

# The host SIL: the generated real-time step at a fixed DT against the simulated RM-10 (SIL_ARGS="-h").
sil: $(STAMP)
	$(HINFGEN) generate rm10 --target ds1103 --out build/sil/rm10
	$(MAKE) -C build/sil/rm10 sil SIL_ARGS="$(SIL_ARGS)"

clean:
	rm -rf $(VENV) build *.egg-info
