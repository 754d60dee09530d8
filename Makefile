# Two entry points for a fresh machine with only Python 3 and make:
#   make demo   -> the paper's three simulations, figures and summary into out/
#   make test   -> the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip

.PHONY: demo test clean

$(VENV)/.base: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e .
	touch $@

$(VENV)/.test: $(VENV)/.base
	$(PIP) install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.base
	$(VENV)/bin/scarasim demo --out out

test: $(VENV)/.test
	$(PY) -m pytest -q src tests

clean:
	rm -rf $(VENV) out .pytest_cache
