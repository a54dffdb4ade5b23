# The two commands of the README: `make run` and `make test`.
# Both create the virtual environment on first use and reinstall when pyproject.toml changes.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
PIP_FLAGS ?= --disable-pip-version-check --quiet

.PHONY: run demo test lint typecheck pytest bench load validation-doc clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install $(PIP_FLAGS) --upgrade pip

$(VENV)/.installed-web: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install $(PIP_FLAGS) -e ".[web]"
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install $(PIP_FLAGS) -e ".[web,test,dask]"
	touch $@ $(VENV)/.installed-web

run: $(VENV)/.installed-web
	@echo "helidyn: dashboard at http://127.0.0.1:8000/ , API docs at http://127.0.0.1:8000/docs (Ctrl-C stops)"
	$(BIN)/helidyn serve

demo: $(VENV)/.installed-web
	$(BIN)/helidyn demo

lint: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(VENV)/.installed-test
	$(BIN)/mypy

pytest: $(VENV)/.installed-test
	$(BIN)/pytest

test: lint typecheck pytest

bench: $(VENV)/.installed-test
	$(BIN)/python bench/modes.py
	$(BIN)/python bench/sweep.py

load: $(VENV)/.installed-test
	$(BIN)/python bench/load.py

validation-doc: $(VENV)/.installed-test
	$(BIN)/python docs/make_validation.py

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .mypy_cache .ruff_cache .hypothesis
