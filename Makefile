# The two commands of README.md: `make run` and `make test`.
# Both create (or reuse) the local virtual environment .venv and install piezokit into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/piezokit run --overwrite

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python bench/engine.py
	$(BIN)/python bench/hysteresis.py
	$(BIN)/python bench/design.py
	$(BIN)/python bench/fit_memory.py --rows 5000000
	$(BIN)/python bench/export.py

clean:
	rm -rf $(VENV) runs build src/*.egg-info
