# The two commands of the README: `make demo` and `make test`. Both bootstrap
# .venv from PyPI (pinned in requirements.txt) on a machine with Python 3.11.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test stress bench experiment chapter3 classifier composite clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

# On your ROS_DOMAIN_ID (0 when unset), as ROS launchers run: a second shell of the same
# environment sees the graph (`arm_launch --isolated` would claim a private domain).
demo: $(STAMP)
	$(BIN)/arm_launch --scenario composite --controller mrac2 --supervisor classifier --bag bags/demo --overwrite --plot bags/demo.png

test: $(STAMP)
	$(BIN)/python -m pytest

# The DDS tests (marker `ros`) STRESS_N times (default 5) with every core busy;
# a table of passes and failures per test. STRESS_ARGS selects other tests.
stress: $(STAMP)
	$(BIN)/python test/stress.py

bench: $(STAMP)
	$(BIN)/python -m arm_graph.bench

experiment: $(STAMP)
	$(BIN)/arm_experiment --scenario all --controller pid computed_torque --out out/experiment

chapter3: $(STAMP)
	$(BIN)/python -m arm_studies.chapter3 --out docs/chapter3 --report docs/chapter3_report.md

classifier: $(STAMP)
	$(BIN)/arm_train_classifier

composite: $(STAMP)
	$(BIN)/python -m arm_studies.composite --out docs/composite --report docs/composite_report.md

clean:
	rm -rf $(VENV) build install log out *.egg-info
