# hinfgen: every target creates .venv itself and installs the package into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
HINFGEN := $(VENV)/bin/hinfgen
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast bench check-generated regenerate sil clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(HINFGEN) model rm10

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow" tests
	$(PY) -m pytest -q -m slow tests

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow" -x tests

bench: $(STAMP)
	$(PY) -m hinfgen.bench

clean:
	rm -rf $(VENV) build *.egg-info
