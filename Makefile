# Two entry points for users: `make demo` and `make test` (see README). Everything else is a step of those.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test build lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@

build: $(STAMP)
	$(BIN)/nibble build

demo: build
	$(BIN)/nibble demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: build lint
	$(BIN)/python -m pytest

bench: build
	$(BIN)/nibble bench

clean:
	rm -rf dist build *.egg-info
