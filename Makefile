# Set-up is two commands: `make demo` and `make test`. Both create .venv on first use.
VENV    ?= .venv
PYTHON  ?= python3
PY      := $(VENV)/bin/python
IMPACTC := $(VENV)/bin/impactc
STAMP   := $(VENV)/.installed

.PHONY: install test test-fast demo lint bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

test: install
	$(PY) -m pytest -q

test-fast: install
	$(PY) -m pytest -q -m "not slow"

demo: install
	$(IMPACTC) check problems/motor.yaml
	$(IMPACTC) solve problems/motor.yaml

lint: install
	$(VENV)/bin/ruff check impactc tests

clean:
	rm -rf $(VENV) build out .pytest_cache

bench: install
	$(PY) benchmarks/bench_solve.py
