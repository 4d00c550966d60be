# navreach: `make run` computes the bundled scenarios, `make test` runs the suite.
# Both set up everything they need: cdd's and GMP's headers (Debian: apt-get), a virtual
# environment in .venv and the package with its test extras.
# macOS: `brew install cddlib gmp` and then, so that pycddlib finds the headers,
#   export CFLAGS="-I$(brew --prefix)/include -I$(brew --prefix)/include/cddlib" LDFLAGS="-L$(brew --prefix)/lib"

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := out

.PHONY: all run test bench clean deps

all: test

deps:
	@if [ ! -e /usr/include/cddlib/cdd.h ] && [ ! -e /usr/include/cdd/cdd.h ] && [ ! -e /usr/local/include/cddlib/cdd.h ] && [ "$$(uname)" = Linux ]; then \
		echo "installing cdd and GMP headers (libcdd-dev libgmp-dev)"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq libcdd-dev libgmp-dev; \
	fi

$(STAMP): pyproject.toml
	$(MAKE) deps
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	touch $(STAMP)

run: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/navreach validate scenarios/*.yaml
	$(BIN)/navreach compute scenarios/*.yaml -o $(OUT)
	$(BIN)/navreach info $(OUT)/gap.h5
	$(BIN)/navreach query $(OUT)/gap.h5 -- -0.5 0.3

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python bench/run.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .hypothesis
