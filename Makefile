# Two entry points for a fresh machine (see README):
#   make report   set up .venv, run every shipped scenario, build the report
#   make test     set up .venv, lint, type-check, run the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup report test lint clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

report: $(STAMP)
	$(BIN)/cdrpm-bench all --out reports

lint: $(STAMP)
	$(BIN)/ruff check cdrpm_ref bench tests
	$(BIN)/ruff format --check cdrpm_ref bench tests
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
