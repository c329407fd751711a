# The README's two commands: `make demo` and `make test`.
# Each makes .venv if it is missing and installs the project into it first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint typecheck unit sitl-test clean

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

# On $(TEST_WORKERS) pytest-xdist workers (one a core here), a test file to a worker
# (conftest.py), the longest first; one test or file runs as ever: `$(BIN)/pytest PATH`.
TEST_WORKERS ?= 2
unit: $(STAMP)
	$(BIN)/pytest -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder \
		companion fakeautopilot tests

test: lint typecheck unit

# The tests against the real flight stacks (docs/sitl.md): each is skipped
# unless its SITL is named, ISOLINE_ARDUPILOT_SITL=.../arducopter and
# ISOLINE_PX4_SITL=.../bin/px4. CI has neither; `make test` skips them too.
sitl-test: $(STAMP)
	@test -n "$$ISOLINE_ARDUPILOT_SITL$$ISOLINE_PX4_SITL" || \
		echo "sitl-test: neither ISOLINE_ARDUPILOT_SITL nor ISOLINE_PX4_SITL is set: all skipped"
	$(BIN)/pytest tests/sitl -v -p no:cacheprovider

clean:
	rm -rf $(VENV) out
