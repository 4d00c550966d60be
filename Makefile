# navreach: `make run` computes the bundled scenarios, `make test` runs the suite,
# `make figures` draws them, `make bench` times them against a reference, `make fuzz`
# throws damaged result files at the reader.
# Both set up everything they need: cdd's and GMP's headers (Debian: apt-get), a virtual
# environment in .venv and the package with its test extras.
# macOS: `brew install cddlib gmp` and then, so that pycddlib finds the headers,
#   export CFLAGS="-I$(brew --prefix)/include -I$(brew --prefix)/include/cddlib" LDFLAGS="-L$(brew --prefix)/lib"

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := out
FIGURES := figures

.PHONY: all run test bench figures clean deps fuzz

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
	$(BIN)/python -m pip install --quiet -e '.[test,bench,cluster]'
	touch $(STAMP)

run: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/navreach validate scenarios/*.yaml
	$(BIN)/navreach compute scenarios/*.yaml -o $(OUT)
	$(BIN)/navreach info $(OUT)/gap.h5
	$(BIN)/navreach info $(OUT)/course-gap-hurdle.h5
	$(BIN)/navreach query $(OUT)/course-gap-hurdle.h5 -- 0.45 0.9
	$(BIN)/navreach simulate $(OUT)/course-gap-hurdle.h5 --start=-0.4,0.6
	$(BIN)/navreach simulate $(OUT)/course-gap-hurdle.h5 --start=-0.4,0.6 --policy max-accel
	$(BIN)/navreach query $(OUT)/gap.h5 -- -0.5 0.3
	$(BIN)/navreach query $(OUT)/hurdle-high.h5 --height 0.65 -- -0.5 0.3
	$(BIN)/navreach simulate $(OUT)/hurdle-high.h5 --start=-0.5,0.3,0.65 -o $(OUT)/hurdle-high-navreach.json
	$(BIN)/navreach simulate $(OUT)/hurdle-high.h5 --start=-0.5,0.3,0.65 --policy max-accel -o $(OUT)/hurdle-high-max-accel.json
	$(BIN)/navreach plot $(OUT)/hurdle-high.h5 --run $(OUT)/hurdle-high-navreach.json --run $(OUT)/hurdle-high-max-accel.json -o $(OUT)/hurdle-high.png
	$(BIN)/navreach info $(OUT)/course-high.h5
	$(BIN)/navreach query $(OUT)/course-high.h5 -- -0.5 0.3
	$(BIN)/navreach simulate $(OUT)/course-high.h5 --start=-0.5,0.3,0.65 -o $(OUT)/course-high-navreach.json
	$(BIN)/navreach simulate $(OUT)/course-high.h5 --start=-0.5,0.3,0.65 --policy max-accel -o $(OUT)/course-high-max-accel.json
	$(BIN)/navreach terrain scenarios/scan-course.csv --hopper scenarios/gap.yaml -o $(OUT)/scan-course-found.yaml --plot $(OUT)/scan-course-found.png
	$(BIN)/navreach simulate $(OUT)/scan-course.h5 --start=-0.5,0.3
	$(BIN)/navreach simulate $(OUT)/reversal.h5 --start 0.6,0.2
	$(BIN)/navreach simulate $(OUT)/reversal.h5 --start 0.6,0.2 --policy max-accel
	$(BIN)/navreach plot $(OUT)/reversal.h5 -o $(OUT)/reversal.png
	$(BIN)/navreach compute scenarios/gap-robust.yaml --nominal -o $(OUT)/gap-robust-nominal.h5 -q
	$(BIN)/navreach simulate $(OUT)/gap-robust-nominal.h5 --start=-0.5,0.3 --noise W --trials 100
	$(BIN)/navreach simulate $(OUT)/gap-robust.h5 --start=-0.5,0.3 --noise W --trials 100
	$(BIN)/navreach plot $(OUT)/gap-robust-nominal.h5 --compare $(OUT)/gap-robust.h5 -o $(OUT)/gap-robust-compare.png

test: $(STAMP)
	$(BIN)/ruff check src tests bench tools
	$(BIN)/mypy
	$(BIN)/python -m pytest -n auto

# The damaged-file tests of tests/test_store.py (flipped bytes, truncation, overwritten
# values: each file must be refused in one line or read unchanged) with many more
# hypothesis examples than `make test` runs.
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=thorough $(BIN)/python -m pytest -q tests/test_store.py -k fuzz
	HYPOTHESIS_PROFILE=thorough $(BIN)/python -m pytest -q tests/test_fuzz_inputs.py

bench: $(STAMP)
	$(BIN)/python bench/run.py $(BENCH_ARGS)
	$(BIN)/python bench/nd.py
	$(BIN)/python bench/heights.py
	$(BIN)/python bench/courseheights.py
	$(BIN)/python bench/query.py
	$(BIN)/python bench/terrain.py
	$(BIN)/python bench/sweep.py
	$(BIN)/python bench/startup.py

# The funnel and sagittal figures of every bundled scenario, with the navreach and
# max-accel runs from its documented start, into figures/ (see docs/figures.md).  A
# scenario with a disturbance (gap-robust) also gets its nominal sets and
# figures/<stem>-compare.png: the nominal and the robust funnel side by side, with one
# seeded noisy navreach run on each.
figures: $(STAMP)
	$(BIN)/python tools/figures.py $(FIGURES) scenarios/*.yaml

clean:
	rm -rf $(VENV) $(OUT) $(FIGURES) .pytest_cache .hypothesis

# Cross-compile the C export of every bundled scenario for a Cortex-M4F and print its flash
# and RAM use from arm-none-eabi-size (see docs/firmware.md).  Debian's gcc-arm-none-eabi is
# installed with apt-get when the cross compiler is missing.
ARM_CC := arm-none-eabi-gcc
ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -std=c99 -Wall -Wextra -Werror -pedantic -Os
FIRMWARE := $(OUT)/firmware

.PHONY: firmware-check
firmware-check: $(STAMP)
	@if ! command -v $(ARM_CC) >/dev/null 2>&1 && [ "$$(uname)" = Linux ]; then \
		echo "installing the ARM cross compiler (gcc-arm-none-eabi)"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq gcc-arm-none-eabi; \
	fi
	mkdir -p $(FIRMWARE)
	@set -e; for f in scenarios/*.yaml; do \
		name=$$(basename $$f .yaml); \
		$(BIN)/navreach compute $$f -o $(FIRMWARE)/$$name.h5 >/dev/null; \
		if ! $(BIN)/navreach export-firmware $(FIRMWARE)/$$name.h5 -o $(FIRMWARE)/$$name; then \
			echo "$$name: not exported (the line above says why)"; continue; \
		fi; \
		$(ARM_CC) $(ARM_FLAGS) -c $(FIRMWARE)/$$name/navreach.c -o $(FIRMWARE)/$$name/navreach.o; \
		arm-none-eabi-size $(FIRMWARE)/$$name/navreach.o | tail -n 1 | awk -v n=$$name \
			'{ printf "%s: flash %d bytes (text %d + data %d), RAM %d bytes (data %d + bss %d)\n", n, $$1 + $$2, $$1, $$2, $$2 + $$3, $$2, $$3 }'; \
		$(BIN)/python -c 'import json, sys; r = json.load(open(sys.argv[1])); print("  tables %d bytes, worst case %d rows, %d multiply-adds, %.1f us at 72 MHz (cycle model), stack %d bytes" % (r["table_bytes"], r["worst_rows"], r["worst_multiply_adds"], r["worst_microseconds"], r["stack_bytes"]))' $(FIRMWARE)/$$name/navreach_report.json; \
	done

# Run the export of every bundled scenario on an emulated Cortex-M4F (QEMU's mps2-an386
# board, a bare-metal harness with semihosting) on a fixed list of states, and compare
# status, steps and u bit for bit with the host build, and with navreach query (see
# docs/firmware.md).  Debian's qemu-system-arm and gcc-arm-none-eabi are installed with
# apt-get when missing.  `make test` runs the same test, skipped without QEMU.
QEMU := qemu-system-arm

.PHONY: firmware-emulate
firmware-emulate: $(STAMP)
	@if { ! command -v $(QEMU) >/dev/null 2>&1 || ! command -v $(ARM_CC) >/dev/null 2>&1; } && [ "$$(uname)" = Linux ]; then \
		echo "installing the ARM emulator and cross compiler (qemu-system-arm gcc-arm-none-eabi)"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq qemu-system-arm gcc-arm-none-eabi; \
	fi
	$(BIN)/python -m pytest -q -s tests/test_firmware.py tests/test_firmware_heights.py -k emulated
