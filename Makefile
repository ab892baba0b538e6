# The two commands: `make demo` (end-to-end demo on the shipped defaults) and `make test`.
# Both create the virtual environment and install the package on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Keep DDS traffic on this host.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: demo test venv bench clean urdf

$(STAMP): requirements.txt requirements-dev.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/affordance-predictor demo

test: $(STAMP)
	$(BIN)/python -m pytest -q test

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_fk.py

urdf: $(STAMP)
	$(BIN)/python -m affordance_predictor.body.urdf affordance_predictor/resources/human.urdf

clean:
	rm -rf $(VENV) build install log out *.egg-info
