# Two entry points for users: `make demo` and `make test` (see README). Everything else is a step of those.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test build lint bench fuzz clean system-deps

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

# What the build and the tests need from Debian, installed when missing (as root, as in CI; otherwise a message
# saying what to install): $(call need,<check>,<packages>,<why>); no comma inside an argument.
define need
@{ $(1); } >/dev/null 2>&1 || { \
  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(2) >/dev/null; \
  else echo "$(3) is missing: run 'sudo apt-get install $(2)'"; exit 1; fi; }
endef

system-deps:
	$(call need,ldconfig -p | grep -q 'libtbb\.so\.12',libtbb12,Intel TBB (libcosim needs it at run time))
	$(call need,command -v $${CC:-gcc} || command -v cc,gcc libc6-dev,a C compiler (the native FMUs))
	$(call need,command -v x86_64-w64-mingw32-gcc,gcc-mingw-w64-x86-64-win32,mingw-w64 (the win64 binaries))
	$(call need,test -x /usr/lib/wine/wine64,wine64,wine64 (the test of the win64 binaries))
	$(call need,command -v cmake,cmake,cmake (FMPy's rebuild from an FMU's sources/ in the tests))

test: system-deps build lint
	$(BIN)/python -m pytest

bench: build
	$(BIN)/nibble bench

# libFuzzer with ASan and UBSan on the native FMUs (fuzz/run.py), FUZZ_SECONDS per target and unit;
# figures to results/FUZZ.md. Not part of `make test`. Needs clang (apt-get install clang).
FUZZ_SECONDS ?= 60
fuzz: build
	@command -v clang >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq clang >/dev/null; \
	  else echo "no clang: run 'sudo apt-get install clang' (libFuzzer comes with it)"; exit 1; fi; }
	$(BIN)/python fuzz/run.py --seconds $(FUZZ_SECONDS)

# mutmut on the master's core (monitor, coupling, atomic, algorithms) against its in-process tests
# (tools/mutation.py; selection in pyproject.toml); report to results/MUTATION.md. Not part of `make test`.
MUTATION_CHILDREN ?= 2
.PHONY: mutation
mutation: build
	$(BIN)/python tools/mutation.py --max-children $(MUTATION_CHILDREN)

clean:
	rm -rf dist build *.egg-info
