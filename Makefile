# Two entry points for a fresh machine (see README):
#   make report   set up .venv, run every shipped scenario, build the report
#   make test     set up .venv, lint, type-check, run the whole test suite
#   make readings the readings study of the tolerance unknowns (docs/tolerance.md)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup system-deps report readings test lint clean

# Debian packages the report and its tests need: chromium prints report.pdf and opens the page
# in the test; poppler-utils gives pdftotext; libosmesa6 (and libegl-mesa0) let MuJoCo render
# offscreen without GPU or display; the DejaVu fonts set the page and the figures.
SYSTEM_DEPS := chromium poppler-utils libosmesa6 libegl-mesa0 fonts-dejavu-core

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

# Installs only what is missing (apt-get update only then); silent when all is there.
system-deps:
	@command -v dpkg >/dev/null 2>&1 || { echo "system-deps: no dpkg; install $(SYSTEM_DEPS) by hand" >&2; exit 0; }; \
	missing=""; \
	for pkg in $(SYSTEM_DEPS); do \
	    dpkg -s $$pkg 2>/dev/null | grep -q '^Status: install ok installed' || missing="$$missing $$pkg"; \
	done; \
	if [ -n "$$missing" ]; then \
	    echo "system-deps: installing$$missing"; \
	    sudo=""; [ "$$(id -u)" = 0 ] || sudo=sudo; \
	    $$sudo apt-get update -qq >/dev/null && \
	    DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -qq $$missing >/dev/null; \
	fi

report: $(STAMP) system-deps
	$(BIN)/cdrpm-bench all --out reports

# The readings of the tolerance study (about 2 min on two cores; not part of `make report`):
# stored in reports/results/tolerance_readings/, which the next report then shows.
readings: $(STAMP)
	$(BIN)/cdrpm-bench run bench/studies/tolerance_readings.toml --out reports

lint: $(STAMP)
	$(BIN)/ruff check cdrpm_ref bench tests
	$(BIN)/ruff format --check cdrpm_ref bench tests
	$(BIN)/mypy

# Both cores, one test file per worker at a time (module fixtures and numba caches are shared).
JOBS ?= 2

test: lint system-deps
	$(BIN)/python -m pytest -n $(JOBS) --dist loadfile

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
