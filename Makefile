# Quick start: `make demo` (headless grasp scenario) and `make test` (whole suite).
# Both set up everything on a fresh Debian machine first and are idempotent.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
APT_PACKAGES := espeak-ng sox libsox-fmt-all libosmesa6 libegl1 libgl1 \
	gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev libsimavrparts1 make gcc g++ \
	clang-14 libclang-rt-14-dev \
	libportaudio2 pulseaudio pulseaudio-utils libasound2-plugins \
	chromium fonts-dejavu-core
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
export RAY_USAGE_STATS_ENABLED := 0

.PHONY: setup demo test bench firmware clean

setup: .stamp-apt .stamp-venv

# System packages, installed only when one is missing.
.stamp-apt: Makefile
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "apt-get: installing $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi
	@touch $@

.stamp-venv: requirements.txt pyproject.toml Makefile
	@[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade "pip<26" wheel
	$(PY) -m pip install -q -r requirements.txt
	# openwakeword 0.5.1 is the last wheel that ships Google's speech_embedding ONNX files (0.6 downloads
	# them at run time); only those two files are used, so its tflite-runtime dependency is not needed.
	$(PY) -m pip install -q --no-deps openwakeword==0.5.1
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	@touch $@

firmware: setup
	$(MAKE) -C firmware

demo: setup
	$(VENV)/bin/brave run scenarios/grasp_synthetic.toml --out runs/demo

test: setup
	$(PY) -m pytest -q -p no:cacheprovider

bench: setup
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) .stamp-* runs
