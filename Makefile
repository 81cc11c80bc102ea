# One command each on a fresh machine with only Python: the venv is made from
# the project's own files the first time, and refreshed when pyproject.toml changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SCENARIO ?= scenarios/quickstart.toml

.PHONY: run test test-slow figures bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dask]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/uavsec run $(SCENARIO) --out results

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

figures:
	@echo "make figures: not yet (issue 5, the paper's figures, has not landed)" >&2; exit 1

bench:
	@echo "make bench: not yet (issue 6, the benchmark, has not landed)" >&2; exit 1

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
