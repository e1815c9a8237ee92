# Two commands do everything on a fresh machine with Python 3.11:
#   make demo   create .venv, install, play a short match cmdash vs chaser, write a JSON result and an animated GIF
#   make test   create .venv, install with the dev, train, ray, video and rllib extras, run the whole test suite (CI runs this)
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
CORE := $(VENV)/.installed-core
FULL := $(VENV)/.installed-test

.PHONY: demo test bench clean clean-kernels

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(CORE): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $(CORE)

# The train extra pins torch==2.13.0, the CPU build (any other torch request pulls a CUDA build).
$(FULL): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[dev,train,ray,video,rllib]"
	touch $(FULL) $(CORE)

demo: $(CORE)
	$(BIN)/cmdash-team match --red cmdash --blue chaser --seed 0 --half-duration 60 --out runs/demo --gif

test: $(FULL)
	$(BIN)/python -m pytest -q -n 2 tests

bench: $(CORE)
	$(BIN)/cmdash-team bench

clean:
	rm -rf $(VENV) runs

# numba's on-disk kernel cache (cache=True) does not notice when a kernel that another module's
# kernel calls has changed: after editing kernels, drop the cache so everything is compiled anew.
clean-kernels:
	find cmdash_team envs policies -name '*.nbi' -delete -o -name '*.nbc' -delete
