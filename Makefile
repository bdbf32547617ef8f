# Two entry points for a fresh machine (see README):
#   make report   set up .venv, run every shipped scenario, build the report
#   make test     set up .venv, lint, type-check, run the whole test suite
#   make readings the readings study of the tolerance unknowns (docs/tolerance.md)
#   make lock     re-resolve requirements.lock (UPGRADE=1: every package to its newest release)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
LOCK   := requirements.lock
# uv installs the lock; its own version is the lock's, so the tool that installs is pinned too.
UV_VERSION := $(shell sed -n 's/^uv==\([^ ]*\).*/\1/p' $(LOCK))

.PHONY: setup system-deps report readings test lint kernels lock clean

# Debian packages the report and its tests need: chromium prints report.pdf and opens the page
# in the test; poppler-utils gives pdftotext; libosmesa6 (and libegl-mesa0) let MuJoCo render
# offscreen without GPU or display; the DejaVu fonts set the page and the figures.
SYSTEM_DEPS := chromium poppler-utils libosmesa6 libegl-mesa0 fonts-dejavu-core

# Python caches the bytecode of what it imports (in .venv and the checkout's __pycache__): a
# shell that sets PYTHONDONTWRITEBYTECODE would make every process compile its imports again,
# about 1.5 s a command, hundreds of times in the tests.
unexport PYTHONDONTWRITEBYTECODE

# The venv holds exactly the lock's packages (sync removes others), then the project itself.
$(STAMP): $(LOCK) pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/uv --version 2>/dev/null | grep -q "^uv $(UV_VERSION)\b" || \
	    $(BIN)/python -m pip install --quiet --disable-pip-version-check "uv==$(UV_VERSION)"
	$(BIN)/uv pip sync --quiet --python $(BIN)/python --require-hashes $(LOCK)
	$(BIN)/uv pip install --quiet --python $(BIN)/python --no-deps -e .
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

# Lint (mypy, one core) and the compile of numba's kernels (tests/numba_cache.py, both cores)
# side by side; the tests then load the compiled kernels from numba's cache. One worker per
# core, each with one BLAS thread (OpenBLAS threads would otherwise wait on each other).
test: $(STAMP) system-deps
	@$(MAKE) --no-print-directory -j2 lint kernels
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -n $(JOBS) --dist loadfile

kernels: $(STAMP)
	$(BIN)/python tests/numba_cache.py

# Exact versions of every runtime and development package, with their hashes, for the Python
# the project supports first (3.11). Without UPGRADE, packages already locked keep their versions.
lock: $(STAMP)
	$(BIN)/uv pip compile pyproject.toml --extra test --python-version 3.11 --generate-hashes \
	    --quiet $(if $(UPGRADE),--upgrade) -o $(LOCK)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
