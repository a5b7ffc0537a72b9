# opsynth: two commands do all set-up on a fresh machine: `make serve` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
WEB_STAMP := service/web/node_modules/.installed

.PHONY: serve test lint typecheck check bench clean chromium

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# torch is installed first, pinned by constraints.txt (the metadata only asks for a range), so
# that pip takes the CPU build kept on disk; the same constraints hold for everything after it.
$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/pip install --quiet -c constraints.txt torch
	$(BIN)/pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

# The web client's chart library and the Swagger UI of /docs come from the npm registry
# (package-lock.json), no CDN; no install scripts run (swagger-ui-dist's would phone home).
$(WEB_STAMP): service/web/package.json service/web/package-lock.json
	npm ci --prefix service/web --ignore-scripts --no-audit --no-fund --silent
	touch $(WEB_STAMP)

serve: $(STAMP) $(WEB_STAMP)
	$(BIN)/opsynth serve --host 127.0.0.1 --port 8000

# Browser tests (tests/web) drive Debian's chromium through Playwright: no browser download.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "browser tests skipped: install chromium (sudo apt-get install chromium)" >&2; fi; }

# mypy cannot follow the editable install's folder mapping, so it checks a tree of links
# that lays the folders out as the installed opsynth package.
TYPECHECK := build/typecheck
PACKAGES := simulator knowledge planner agent service benchmarks
$(TYPECHECK)/opsynth/__init__.py: opsynth/__init__.py
	rm -rf $(TYPECHECK) && mkdir -p $(TYPECHECK)/opsynth
	ln -s ../../../opsynth/__init__.py ../../../opsynth/py.typed $(TYPECHECK)/opsynth/
	for p in $(PACKAGES); do ln -s ../../../$$p $(TYPECHECK)/opsynth/$$p; done

test: $(STAMP) $(WEB_STAMP) chromium $(TYPECHECK)/opsynth/__init__.py
	$(BIN)/ruff check .
	$(BIN)/mypy -p opsynth
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP) $(TYPECHECK)/opsynth/__init__.py
	$(BIN)/mypy -p opsynth

bench: $(STAMP)
	$(BIN)/opsynth bench simulator --json

clean:
	rm -rf $(VENV) build *.egg-info
