# Quick start (see README): `make run` sets up and runs the main job, `make test` sets up and tests.
PYTHON ?= python3
export MUJOCO_GL ?= egl

.PHONY: setup setup-test run test lint limits-soak examples

setup:
	$(PYTHON) -m pip install -q -e .

setup-test:
	$(PYTHON) -m pip install -q -e ".[test]"

run: setup
	$(PYTHON) cli.py compile specs/cylinder_lwr.yaml --target casadi --out generated/cylinder_lwr
	$(PYTHON) cli.py compile specs/cylinder_lwr.yaml --target c --out generated/cylinder_lwr_c
	$(PYTHON) cli.py compile specs/cylinder_lwr.yaml --target fmu --out generated/cylinder_lwr_fmu
	$(PYTHON) cli.py inspect specs/cylinder_lwr.yaml
	$(PYTHON) cli.py reproduce --out runs --backend c

lint:
	$(PYTHON) -m ruff check .
	$(PYTHON) -m ruff format --check .
	$(PYTHON) -m mypy

test: setup-test lint
	$(PYTHON) -m pytest -q

# issue 11: SNS against the LP/QP reference and 100,000 random problems per spec (a few minutes)
limits-soak: setup-test
	$(PYTHON) benchmarks/limits_soak.py

# issue 13: every scenario of specs/examples/scenarios/ in full with the C controller, each
# report in runs/examples/NAME/summary.md and the index runs/examples/EXAMPLES.md
examples: setup
	$(PYTHON) cli.py examples --out runs/examples --backend c
