# Fresh-machine set-up and the two user commands (see README).
#   make demo   run the main job on a built-in song
#   make test   run the whole test suite
#   make test-fast  the tests not marked slow (the edit–run loop; make test before pushing)
#   make check  lint + format check (ruff), type check (ty), import contracts (import-linter)
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat requirements.lock pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: demo test test-fast check bench system-deps venv clean

venv: $(STAMP)

$(STAMP): requirements.lock pyproject.toml scripts/install-system-deps.sh
	bash scripts/install-system-deps.sh
	@test -x $(BIN)/python || { command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (Python 3.11 is required)" >&2; exit 2; }; $(PYTHON) -m venv $(VENV); }
	$(BIN)/python -m pip install --quiet --upgrade pip==24.3.1
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	rm -f $(VENV)/.installed-*
	touch $@

system-deps:
	bash scripts/install-system-deps.sh

demo: $(STAMP)
	bash scripts/demo.sh

# Two worker processes, each taking whole test files (their module fixtures — trained runs, fresh
# interpreters — are built once); TEST_WORKERS=0 runs the suite in this one process.
TEST_WORKERS ?= 2
test: $(STAMP)
	@# pytest exits 5 when it collected nothing: treat that as a failure.
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile; rc=$$?; [ $$rc -ne 5 ] || echo "error: no tests were collected" >&2; exit $$rc

# The tests not marked slow (pyproject.toml's pytest markers: training, long planner set-ups, fresh
# interpreters of mjlab, subprocess CLIs, video) for the edit–run loop; whole files per worker as above.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not slow"; rc=$$?; [ $$rc -ne 5 ] || echo "error: no tests were collected" >&2; exit $$rc

# Every step runs even when an earlier one fails; the target fails if any did.
check: $(STAMP)
	@rc=0; \
	$(BIN)/ruff check src tests bench || rc=1; \
	$(BIN)/ruff format --check src tests bench || rc=1; \
	$(BIN)/ty check src || rc=1; \
	$(BIN)/lint-imports --no-cache --no-logo || rc=1; \
	exit $$rc

bench: $(STAMP)
	$(BIN)/robot-drummer bench --device cpu

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
