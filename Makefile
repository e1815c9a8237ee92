# Two commands do everything on a fresh machine with Python 3.11:
#   make demo   create .venv, install, play a short match, write a JSON result and an animated GIF
#   make test   create .venv, install with the dev extra, run the test suite
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench venv clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/cmdash-team match --red chaser --blue random --seed 0 --half-duration 60 --out runs/demo --gif

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 tests

bench: $(STAMP)
	$(BIN)/cmdash-team bench

clean:
	rm -rf $(VENV) runs
