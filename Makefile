# Set-up is two commands: `make demo` and `make test`. Both create .venv on first use.
VENV    ?= .venv
PYTHON  ?= python3
PY      := $(VENV)/bin/python
IMPACTC := $(VENV)/bin/impactc
STAMP   := $(VENV)/.installed

.PHONY: install test test-fast test-profile demo lint bench offset-free fuzz clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

# both cores (pytest-xdist); the 25 slowest tests at the end of every run, CI's log included
PYTEST := $(PY) -m pytest -q -n 2 --durations=25
# what needs none of these: C, long runs, Octave, sanitizers, QEMU
FAST := not (c or slow or octave or sanitize or qemu)

test: install
	$(PYTEST)

test-fast: install
	$(PYTEST) -m "$(FAST)"

# every test's duration, slowest first
test-profile: install
	$(PY) -m pytest -q -n 2 --durations=0

demo: install
	$(IMPACTC) check problems/motor.yaml
	$(IMPACTC) build problems/motor.yaml -o build/motor
	./build/motor/hello_world_motor

# The IMPACT paper's application: offset-free vs plain MPC of the DC motor, with its figure.
offset-free: install
	cd examples/motor_offset_free && ../../$(PY) offset_free.py --plot motor_offset_free.png

# Many more mutants of the examples than make test checks, each `impactc check` in its own
# process under 20 s and 2 GB; a failing one is kept in fuzz-failures/. COUNT=, SEED= to vary.
COUNT ?= 3000
SEED ?= 1
fuzz: install
	$(PY) tests/fuzz.py $(COUNT) $(SEED)

lint: install
	$(VENV)/bin/ruff check impactc tests examples benchmarks

clean:
	rm -rf $(VENV) build out .pytest_cache

IMPACT_VENV := .venv-impact

# IMPACT (impact-meco) lives in its own environment: it pins its own casadi and rockit.
$(IMPACT_VENV)/.installed:
	$(PYTHON) -m venv $(IMPACT_VENV)
	$(IMPACT_VENV)/bin/python -m pip install --quiet --disable-pip-version-check impact-meco
	touch $@

bench: install $(IMPACT_VENV)/.installed
	$(PY) benchmarks/bench_solve.py
	$(PY) benchmarks/bench_export.py
	$(PY) benchmarks/bench_campaign.py
