# Entry points for a fresh machine with only Python 3 and make:
#   make demo   -> the paper's three simulations, figures and summary into out/
#   make test   -> the whole test suite, the tutorial notebooks and the docs build included
#   make docs   -> the documentation site into site/
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
# the editable installs skip the build backend's warm-up: `scarasim warmup` below compiles once
PIP    := SCARASIM_PRECOMPILE=0 $(PY) -m pip

.PHONY: demo test docs bench clean chromium

$(VENV)/.base: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e .
	$(VENV)/bin/scarasim warmup  # compile the kernels once now, not in the first command
	touch $@

# --no-compile: no .pyc up front for the test extra's packages (thousands of files, sympy's
# alone 8 s of CPU); Python writes them for the modules the tests import, as it imports them
$(VENV)/.test: $(VENV)/.base
	$(PIP) install --quiet --no-compile -e '.[test]'
	touch $@

$(VENV)/.docs: $(VENV)/.base
	$(PIP) install --quiet -e '.[docs]'
	touch $@

$(VENV)/.bench: $(VENV)/.base
	$(PIP) install --quiet -e '.[bench]'
	touch $@

# The browser tests drive Debian's Chromium (Playwright's own browser download is not used);
# the MP4 animation test uses ffmpeg.
chromium:
	@command -v chromium >/dev/null 2>&1 && command -v ffmpeg >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium and ffmpeg for the browser and animation tests"; \
	  apt-get update -q >/dev/null && apt-get install -y -q chromium ffmpeg >/dev/null; }

demo: $(VENV)/.base
	$(VENV)/bin/scarasim demo --out out

# docs/tutorials: nbmake runs each notebook in a fresh kernel.  -n auto: one worker a core;
# tests/conftest.py groups what must run on one worker and hands the heaviest groups out first
test: $(VENV)/.test chromium
	$(PY) -m pytest -q -n auto --dist loadgroup --no-loadscope-reorder \
	  --nbmake --nbmake-timeout=300 src tests docs/tutorials

docs: $(VENV)/.docs
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir site

bench: $(VENV)/.bench
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) out site .pytest_cache
