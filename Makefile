# The README's two commands: `make demo` and `make test`.
# Each makes .venv if it is missing and installs the project into it first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint typecheck unit clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/companion demo missions/demo.yaml --out out/demo --speedup 5

lint: $(STAMP)
	$(BIN)/ruff check companion fakeautopilot tests benchmarks
	$(BIN)/ruff format --check companion fakeautopilot tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy companion fakeautopilot

unit: $(STAMP)
	$(BIN)/pytest companion fakeautopilot tests

test: lint typecheck unit

clean:
	rm -rf $(VENV) out
