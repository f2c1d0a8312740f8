# Each target bootstraps .venv on a fresh machine, then runs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint typecheck bench docs clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/bar validate configs/bar_lite.yaml
	$(BIN)/bar sim configs/bar_lite.yaml --record out/bar_lite.mcap --plot out/bar_lite.png \
		--summary out/bar_lite.json

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check bar tests bench
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/tick.py
	$(BIN)/python bench/modes.py

docs: $(STAMP)
	$(BIN)/python -m bar.modes.export --update-docs

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache .hypothesis
