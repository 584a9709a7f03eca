# Two set-up commands for a fresh machine: `make run` and `make test`.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
BENCH  := $(VENV)/bin/bssrdf-bench
STAMP  := $(VENV)/.installed
STORE  ?= results/bssrdf.sqlite
BPY    := 5.0.1

.PHONY: run test bench nightly clean

$(STAMP): pyproject.toml .ci/system-deps
	./.ci/system-deps
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	# bpy (Cycles) pins numpy < 2: installed apart, run in a child process (impl_cycles/install.py)
	[ -d $(VENV)/bpy/bpy-$(BPY).dist-info ] || $(PY) -m pip install -q --no-warn-conflicts --target $(VENV)/bpy 'bpy==$(BPY); python_version == "3.11"'
	touch $@

run: $(STAMP)
	$(BENCH) run smoke --store $(STORE)

test: $(STAMP)
	$(PY) -m pytest -q --benchmark-disable -p no:cacheprovider tests

bench: $(STAMP)
	$(PY) -m pytest -q tests/benchmarks --benchmark-only --benchmark-autosave --benchmark-save-data

# The report runs even when jobs failed (it flags ok -> failed as a regression); the target fails if anything did.
# Benchmarks are timed in CPU seconds (other processes' load barely moves them) and judged against the
# sessions before (docs/report.md); the rates of that judgment are measured by `make bench`, not here.
NIGHTLY_BENCH := --benchmark-only --benchmark-autosave --benchmark-save-data \
	--benchmark-timer=tests.benchmarks.cpu_time.cpu_seconds --deselect tests/benchmarks/test_perf_rates.py
# NIGHTLY_SUITE / NIGHTLY_NAME: another suite file and its name, run as the nightly is (docs/measured/nightly-934.sh).
NIGHTLY_SUITE ?= nightly
NIGHTLY_NAME  ?= nightly
ifneq ($(NIGHTLY_SUITE),nightly)
ifeq ($(NIGHTLY_NAME),nightly)
$(error NIGHTLY_SUITE=$(NIGHTLY_SUITE) needs NIGHTLY_NAME=<its suite name>: the report compares runs of one suite)
endif
endif
nightly: $(STAMP)
	status=0; \
	$(BENCH) run $(NIGHTLY_SUITE) --store $(STORE) --no-report || status=1; \
	$(PY) -m pytest -q tests/benchmarks $(NIGHTLY_BENCH) || status=1; \
	$(BENCH) report latest --suite $(NIGHTLY_NAME) --baseline previous --store $(STORE) \
		--out results/report-$(NIGHTLY_NAME) --fail-on-regression || status=1; \
	exit $$status

clean:
	rm -rf $(VENV) .benchmarks results
