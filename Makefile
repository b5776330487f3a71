# Two entry points on a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test bench convergence clean

$(STAMP): setup.py package.xml scripts/register_ament.py
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q -e '.[ros,dev]'
	$(VENV)/bin/python scripts/register_ament.py   # the ament index: launch_ros finds it
	touch $(STAMP)

demo: $(STAMP)
	scripts/demo.sh

test: $(STAMP)
	ROS_LOG_DIR=$$(mktemp -d) $(VENV)/bin/pytest -q

bench: $(STAMP)
	$(VENV)/bin/python benchmarks/run.py

convergence: $(STAMP)
	$(VENV)/bin/python benchmarks/convergence.py --case fig8 --case zeta0.2 --case supercritical \
		--method superposition --method newmark

clean:
	rm -rf out build install log
