# Two entry points for users: `make demo` and `make test` (see README; `make test-fast`: its quick tier). Everything else is a step of those.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test test-fast build lint bench fuzz clean system-deps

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
	$(call need,command -v clang,clang,clang (the native sources compile without a warning in it too))
	$(call need,test -d /usr/share/i18n/locales,locales,the locale sources (the FMUs' messages in a German locale))
	@locale -a 2>/dev/null | grep -qi '^de_DE\.utf-\?8$$' || localedef -i de_DE -f UTF-8 de_DE.UTF-8 2>/dev/null || \
	  { echo "no de_DE locale: run 'sudo localedef -i de_DE -f UTF-8 de_DE.UTF-8'"; exit 1; }

# The tests (docs/TESTING.md): `make test` runs every one of them, on PYTEST_WORKERS xdist workers
# in a random order whose seed pytest prints (pytest-randomly); `make test-fast` the in-process tier.
# The tests of one unit's derivation share a worker (--dist loadgroup, tests/derivations.py).
PYTEST_WORKERS ?= auto
PYTEST := $(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadgroup -p randomly
FAST   := not slow and not interop and not cluster and not subprocess

test: system-deps build lint
	$(PYTEST)

# No `build`: the tests rebuild dist/ themselves when its sources changed (tests/conftest.py).
test-fast: $(STAMP)
	$(PYTEST) -m "$(FAST)"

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
