# The two commands that do everything on a fresh machine: `make reproduce`, `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: reproduce test test-fast fuzz bench lint typecheck format docs clean

# (Re)create the venv and install the project when it is missing or older than pyproject.toml.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

reproduce: $(STAMP)
	$(BIN)/drake-cell reproduce -o results

test: $(STAMP)
	$(BIN)/python -m pytest -q

# Everything but the tests marked slow (the whole study, the fresh installs): for a quick check while editing.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

# The property-based tests of tests/test_fuzz.py with 20 times the examples of `make test`, new ones each run,
# and the optimiser's no-false-failed test on 32 random tasks (6 in `make test`).
fuzz: $(STAMP)
	DRAKE_CELL_FUZZ=long $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_fuzz.py
	DRAKE_CELL_RANDOM_TASKS=32 $(BIN)/python -m pytest -q tests/test_reliability_optimizer.py

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/pyright

# The API reference, generated from the docstrings into docs/api/ (not committed): the public API, then each
# layer's (each package's __all__).
docs: $(STAMP)
	$(BIN)/pdoc -d google -o docs/api drake_cell drake_cell.numerics drake_cell.trajectories drake_cell.cell \
		drake_cell.pipeline drake_cell.optimization drake_cell.render drake_cell.paper

format: $(STAMP)
	$(BIN)/ruff format . && $(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) results
