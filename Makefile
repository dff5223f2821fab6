# `make run` and `make test` create .venv themselves on a fresh machine, with the versions
# pinned in requirements.lock (Python 3.11, linux), then the project itself, editable,
# and compile numba's closed loop into its cache (so the first start is a warm one).
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements.lock
# `make lock` runs uv from a venv of its own, so the tool never enters the locked set.
UV_VERSION := 0.13.15
TOOLS := $(VENV)/tools

.PHONY: run test lint bench mutate mutate-scenario lock clean docs docs-serve docs-screenshots

$(STAMP): pyproject.toml $(LOCK)
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q -r $(LOCK)
	$(BIN)/pip install -q --no-deps --no-build-isolation -e .
	$(BIN)/orbitland precompile  # compile numba's closed loop once, now
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/python app.py

# The headless tests on up to TEST_WORKERS cores (pytest-xdist; a test file stays on one
# worker, so its module fixtures are made once), then the tests that time themselves
# against the wall clock alone: the browser tests (latency, frame rate), the dashboard's
# traffic and pose-only updates at 30 Hz, and the hostile-input runs' time bounds.
TEST_WORKERS ?= auto
ALONE_TESTS := tests/browser tests/test_dashboard.py tests/test_hostile_input.py

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --maxprocesses 4 --dist loadfile \
	  $(addprefix --ignore=,$(ALONE_TESTS))
	$(BIN)/python -m pytest -q $(ALONE_TESTS)

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python -m orbitland_viz.bench

# Mutation testing of the core modules with their fast tests ([tool.mutmut] in
# pyproject.toml; score and survivors in docs/mutation_testing.md). Not part of `make test`
# or CI: it takes one to several hours on 2 cores shared with other jobs. MUTATE_TIMEOUT (s)
# bounds the run (mutmut keeps each result as it comes); the progress log goes to
# mutants/run.log. MUTANTS picks mutants by name (globs, e.g. 'orbitland_viz.metrics*');
# MUTATE_TESTS narrows the test selection to the node ids starting with one of its
# prefixes (tests/conftest.py); MUTATE_CHILDREN is mutmut's --max-children.
# `make mutate-scenario` runs scenario.py's mutants with scenario's own tests only.
MUTATE_TIMEOUT ?= 3600
MUTATE_CHILDREN ?= 2
MUTANTS ?=
MUTATE_TESTS ?=
SCENARIO_TESTS := tests/test_scenario.py tests/test_field_ranges.py \
  tests/test_harmonics_scenario.py tests/test_plate_motion.py \
  tests/test_hostile_input.py tests/test_resource_bounds.py

mutate: $(STAMP)
	mkdir -p mutants
	ORBITLAND_MUTATE_TESTS="$(MUTATE_TESTS)" timeout $(MUTATE_TIMEOUT) nice -n 19 \
	  $(BIN)/mutmut run --max-children $(MUTATE_CHILDREN) $(MUTANTS) > mutants/run.log 2>&1 || true
	$(BIN)/mutmut export-cicd-stats && cat mutants/mutmut-cicd-stats.json
	$(BIN)/mutmut results

mutate-scenario:
	$(MAKE) mutate MUTANTS="'orbitland_viz.scenario*'" MUTATE_TESTS="$(SCENARIO_TESTS)"

# Re-resolve requirements.lock after a change of pyproject.toml, keeping the pins that
# still fit; `make lock UPGRADE=1` moves every pin to the newest version allowed.
lock:
	test -x $(TOOLS)/bin/uv || ($(PY) -m venv $(TOOLS) && \
	  $(TOOLS)/bin/pip install -q "uv==$(UV_VERSION)")
	$(TOOLS)/bin/uv pip compile pyproject.toml --extra test --python-version 3.11 \
	  --python-platform linux $(if $(UPGRADE),--upgrade) \
	  --custom-compile-command "make lock" -o $(LOCK)

clean:
	rm -rf $(VENV)

# The documentation site (mkdocs.yml): `make docs` builds it into site/ and fails on any
# warning (a broken link, a page left out of the nav, an unresolved API reference);
# `make docs-serve` serves it on loopback while you edit; `make docs-screenshots` makes the
# dashboard page's pictures with `orbitland snapshot` (headless Chromium).
DOCS_PORT ?= 8000
DOCS_TABS := Plots Phase Design Touchdown Basin Map Robustness

docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

docs-serve: $(STAMP)
	$(BIN)/mkdocs serve --strict --dev-addr 127.0.0.1:$(DOCS_PORT)

docs-screenshots: $(STAMP)
	$(BIN)/orbitland snapshot --preset paper-case1 --t 10 --out docs/img/scene.png
	$(BIN)/orbitland snapshot --preset paper-case1 --t 10 --page --out docs/img/dashboard.png
	for tab in $(DOCS_TABS); do \
	  $(BIN)/orbitland snapshot --preset paper-case1 --t 10 --page --tab $$tab \
	    --out docs/img/tab_$$(echo $$tab | tr A-Z a-z).png || exit 1; \
	done
