# opsynth: two commands do all set-up on a fresh machine: `make serve` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: serve test lint typecheck check bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# torch is installed first and pinned so that pip takes the CPU build kept on disk.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet "torch==2.13.0"
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $(STAMP)

# Until the service lands (issue 5) this runs the command-line MAL03 simulation.
serve: $(STAMP)
	$(BIN)/opsynth simulate --scenario mal03 --param magnitude=1.2

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy simulator knowledge planner agent service
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy simulator knowledge planner agent service

bench: $(STAMP)
	$(BIN)/opsynth bench simulator --json

clean:
	rm -rf $(VENV) build *.egg-info
