# Two commands do all set-up on a fresh machine:
#   make run    create .venv, install sskt, reproduce the headline result
#   make test   create .venv, install sskt with its test tools, run the whole test suite
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
OUT    ?= out

.PHONY: run test venv lammps bench reproduce-all docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

venv: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"

# the headline result: homogeneous cooling (paper fig. 9) on the built-in DEM engine vs every model
run: venv
	$(BIN)/sskt reproduce fig9 --quick --out $(OUT)/reproduce

# the LAMMPS backend (optional): the lammps wheel + mpich; `make test LAMMPS=0` skips it (its tests then skip)
LAMMPS ?= 1
lammps: venv
	$(BIN)/python -m pip install --quiet -e ".[test,lammps]" || echo "make lammps: could not install the LAMMPS wheel; its tests will skip"

test: venv $(if $(filter 1,$(LAMMPS)),lammps)
	$(BIN)/python -m pytest

bench: venv
	$(BIN)/python benchmarks/bench_closures.py
	$(BIN)/python benchmarks/bench_dem.py

# every figure and table of the paper plus the claims report (quick size)
reproduce-all: venv
	$(BIN)/sskt reproduce all --quick --out $(OUT)/reproduce

# the documentation site (Sphinx, warnings as errors) into site/
docs: venv
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs site

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache site
