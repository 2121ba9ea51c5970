# The two commands of the README: `make demo` and `make test`. Both bootstrap
# .venv from PyPI (pinned in requirements.txt) on a machine with Python 3.11.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# Numeric kernels pinned for every target (arm_interfaces/kernels.py): numpy's SIMD dispatch capped
# at AVX2 and OpenBLAS's Haswell kernels, so runs and generated files have the same bits on any
# x86-64 machine of that level or above.
export NPY_DISABLE_CPU_FEATURES = X86_V4 AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR
export OPENBLAS_CORETYPE = Haswell

.PHONY: venv demo test stress bench experiment chapter3 chapter4 chapter5 classifier composite dnn-weights chapter4-arm vsc_nn clean mapping reports reports-check test-fast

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

# The HTML report's test renders the page in Debian's headless Chromium: installed here when it
# is missing and we are root (CI); without it that test fails.
# TEST_WORKERS pytest-xdist workers (default 2, the CI machine's cores), each test file on one worker
# so that a module's fixture runs once; every DDS test claims its own domain by a lock (ros_harness).
TEST_WORKERS ?= 2
test: $(STAMP)
	@if ! command -v chromium >/dev/null && [ "$$(id -u)" = 0 ]; then apt-get update && apt-get install -y chromium; fi
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

# The tests marked neither `ros` (DDS) nor `slow`: under a minute on 2 cores.
test-fast: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -m "not ros and not slow"

# The DDS tests (marker `ros`) STRESS_N times (default 5) with every core busy;
# a table of passes and failures per test. STRESS_ARGS selects other tests.
stress: $(STAMP)
	$(BIN)/python test/stress.py

# The bench-only extras (requirements-bench.txt: MuJoCo, py-spy) go into the same venv first;
# demo and test do not need them.
BENCH_STAMP := $(VENV)/.bench-installed
$(BENCH_STAMP): $(STAMP) requirements-bench.txt
	$(BIN)/python -m pip install --quiet -r requirements-bench.txt
	touch $(BENCH_STAMP)

bench: $(BENCH_STAMP)
	$(BIN)/python -m arm_graph.bench
	$(BIN)/python -m arm_graph.bench_profile
	$(BIN)/python -m arm_graph.bench_node_step
	$(BIN)/python -m arm_graph.bench_jit
	$(BIN)/python -m arm_graph.sweep_bench

# The 1,000-run sweep of docs/performance.md's table, timed (a few minutes on 2 cores).
.PHONY: sweep-demo
sweep-demo: $(STAMP)
	$(BIN)/python -m arm_graph.sweep_bench --sweep-demo docs/sweeps/demo_1000.yaml

experiment: $(STAMP)
	$(BIN)/arm_experiment --scenario all --controller pid computed_torque --out out/experiment

chapter3: $(STAMP)
	$(BIN)/python -m arm_studies.chapter3 --out docs/chapter3 --report docs/chapter3_report.md

# Both Chapter 4 pages: the SISO examples (4.1-4.5) and the dnn arm controller of Sec. 4.5.
chapter4: $(STAMP) chapter4-arm
	$(BIN)/python -m arm_studies.chapter4 --out docs/chapter4 --report docs/chapter4_report.md

classifier: $(STAMP)
	$(BIN)/arm_fix_thresholds
	$(BIN)/arm_train_classifier

composite: $(STAMP)
	$(BIN)/python -m arm_studies.composite --out docs/composite --report docs/composite_report.md

# The dnn controller's networks (arm_train_dnn), then their check; the Sec. 4.5 arm study and its page.
dnn-weights: $(STAMP)
	$(BIN)/arm_train_dnn
	$(BIN)/arm_train_dnn --check

chapter4-arm: $(STAMP)
	$(BIN)/python -m arm_studies.chapter4_arm --out docs/chapter4_arm --report docs/chapter4_arm_report.md
	$(BIN)/python -m arm_studies.chapter4_arm --out docs/chapter4_arm --report docs/chapter4_arm_report.md --check

chapter5: $(STAMP)
	$(BIN)/python -m arm_studies.chapter5 --out docs/chapter5 --report docs/chapter5_report.md

mapping: $(STAMP)
	$(BIN)/python -m arm_studies.mapping --out docs/mapping

# Every study page (arm_studies/reports.py lists them), one after the other: the long runs are
# chapter3 and composite. reports-check: a fresh run of each, compared byte for byte with docs/
# (the composite page's wall-time decision times left out).
reports: $(STAMP)
	$(BIN)/python -m arm_studies.reports

reports-check: $(STAMP)
	$(BIN)/python -m arm_studies.reports --check

vsc_nn: $(STAMP)
	$(BIN)/python -m arm_runtime.train_vsc

clean:
	rm -rf $(VENV) build install log out *.egg-info
