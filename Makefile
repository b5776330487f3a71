# Two entry points on a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): setup.py package.xml
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q -e '.[ros,dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/transrad-fig7 --f-max 250 500 1000 --events 10 -o out/fig7

test: $(STAMP)
	ROS_LOG_DIR=$$(mktemp -d) $(VENV)/bin/pytest -q

bench: $(STAMP)
	$(VENV)/bin/python benchmarks/run.py

clean:
	rm -rf out build install log
