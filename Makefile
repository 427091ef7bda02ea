# kneestab: every target sets itself up on a fresh machine (venv, install, compile).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out

.PHONY: install build test demo derive bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,derive]"
	touch $(STAMP)

install: $(STAMP)

build: install            ## compile the generated kernels into the per-user cache
	$(PY) -m kneestab build

test: build               ## lint, then all tests on every core (includes the generated/ <-> derivations/ sync check)
	$(PY) -m ruff check .
	$(PY) -m pytest -n auto --dist loadfile

demo: build               ## the whole method on the shipped synthetic subject: fit -> analyze -> compare
	$(PY) -m kneestab demo --out $(OUT)/demo

derive: install           ## regenerate generated/ from derivations/ (SymPy, pinned)
	PYTHONHASHSEED=0 $(PY) -m derivations

bench: build              ## speed and memory table
	$(PY) -c "import numba" 2>/dev/null || $(PY) -m pip install --quiet -e ".[bench]"
	$(PY) bench/bench.py

clean:
	rm -rf $(VENV) $(OUT) build dist *.egg-info .pytest_cache
