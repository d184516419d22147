# The two commands of the README:
#   make run   - set up the virtual environment and run the package's main job
#   make test  - set up the virtual environment (with test tools) and run every test
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= results

.PHONY: run test bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(VENV)/.runtime: requirements.txt requirements-core.txt setup.py | $(BIN)/python
	$(BIN)/pip install -q -r requirements.txt
	$(BIN)/pip install -q --no-deps -e .
	touch $@

$(VENV)/.testing: requirements-test.txt $(VENV)/.runtime
	$(BIN)/pip install -q -r requirements-test.txt
	touch $@

run: $(VENV)/.runtime
	$(BIN)/puma-fuzzy-ctc run --mode lyapunov --scenario step --duration 5 --out $(OUT)/run

# LOAD=20: run the suite while a SCHED_FIFO spinner per CPU takes 20 % of it in bursts
# (`puma-fuzzy-ctc load`, docs/reliability.md), as a busy shared host does.
test: $(VENV)/.testing
	$(if $(LOAD),$(BIN)/puma-fuzzy-ctc load --share $(LOAD) -- )$(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(VENV)/.runtime
	$(BIN)/puma-fuzzy-ctc bench

clean:
	rm -rf $(VENV) build install log *.egg-info
