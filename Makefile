# dmp-ibvs: the two set-up-and-go commands are `make demo` and `make test` (see README.md).
# Both install what they need (Debian packages, the rerun viewer) and skip what is there.

SHELL := /bin/bash
CARGO_TARGET_DIR ?= $(HOME)/.cache/dmp-ibvs-target
export CARGO_TARGET_DIR
RERUN_VERSION := 0.36.3
DEB_PACKAGES := pkg-config libopencv-dev clang libclang-dev
# The window (`--features gui`): udev for the viewer's build; Xvfb and Mesa's software Vulkan
# driver for the headless window test and the README's screenshot.
GUI_PACKAGES := libudev-dev xvfb xauth mesa-vulkan-drivers
BIN := $(CARGO_TARGET_DIR)/release/dmp-ibvs
# Extra flags for `make test`'s cargo, e.g. CARGO_TEST_FLAGS=--timings for a build-time report.
CARGO_TEST_FLAGS ?=

.PHONY: demo test deps gui-deps browser-deps slurm-deps install-debs viewer build gui screenshot web-screenshot bench bench-speed bench-visp visp-compare assets report

## Debian packages the crates build against (installed only when missing).
deps:
	@$(MAKE) --no-print-directory install-debs PACKAGES="$(DEB_PACKAGES)"

gui-deps: deps
	@$(MAKE) --no-print-directory install-debs PACKAGES="$(GUI_PACKAGES)"

## Debian's chromium and Node's playwright-core, for the browser test of `run --serve-web`.
browser-deps:
	@command -v npm >/dev/null || $(MAKE) --no-print-directory install-debs PACKAGES="nodejs npm"
	@$(MAKE) --no-print-directory install-debs PACKAGES="chromium"
	@[ -d tests/browser/node_modules/playwright-core ] || \
	  (cd tests/browser && npm ci --no-audit --no-fund --silent)

## Debian's Slurm and munge, for the test that submits docs/cluster/slurm_sweep.sh to a one-node
## Slurm (tests/slurm/cluster.sh starts and stops its daemons; `ip` sets up its loopback).
slurm-deps:
	@$(MAKE) --no-print-directory install-debs PACKAGES="slurm-wlm munge iproute2"

install-debs:
	@missing=""; for p in $(PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

## The rerun viewer from PyPI at the crate's version (installed only when missing or different).
viewer:
	@if rerun --version 2>/dev/null | grep -q "$(RERUN_VERSION)"; then :; else \
	  echo "installing rerun-sdk==$(RERUN_VERSION)"; \
	  python3 -m pip install --quiet "rerun-sdk==$(RERUN_VERSION)"; \
	fi

## The binary: built into $(CARGO_TARGET_DIR) and put on the PATH (cargo's bin folder,
## ~/.cargo/bin) by that one build, so that the README's `dmp-ibvs ...` commands run as typed.
build: gui-deps
	cargo install --path . --locked --force
	@command -v dmp-ibvs >/dev/null || echo "note: put $${CARGO_HOME:-$$HOME/.cargo}/bin on your PATH to type dmp-ibvs"

## Experiment 1: writes exp1.rrd, and opens the viewer on it where a display is available.
demo: build viewer
	$(BIN) run scenes/exp1.toml --save exp1.rrd
	@if [ -n "$$DISPLAY$$WAYLAND_DISPLAY" ]; then rerun exp1.rrd & else \
	  echo "no display: open the recording later with 'rerun exp1.rrd'"; fi

## The interactive workbench on Experiment 1: the Rerun viewer and the control panel in one
## window (needs a display).
gui: build
	$(BIN) gui scenes/exp1.toml

## The README's picture of the window, made headless under Xvfb.
screenshot: build
	XDG_RUNTIME_DIR=$${XDG_RUNTIME_DIR:-$$(mktemp -d)} xvfb-run -a -s "-screen 0 1600x1000x24" \
	  $(BIN) gui scenes/exp1.toml --screenshot-to docs/workbench.png --after 21.9

## The README's picture of the browser view: Experiment 1 served with --serve-web on loopback,
## drawn by headless chromium.
web-screenshot: build browser-deps
	@$(BIN) run scenes/exp1.toml --serve-web --web-port 9190 --grpc-port 9977 > /tmp/dmp-ibvs-web.log & \
	  pid=$$!; trap "kill -INT $$pid" EXIT; \
	  until grep -q "serves its recording" /tmp/dmp-ibvs-web.log; do sleep 0.2; done; \
	  url=$$(sed -n 's/^serving the web viewer: open //p' /tmp/dmp-ibvs-web.log); \
	  node tests/browser/screenshot.mjs "$$url&renderer=webgl" docs/web_viewer.png 300 240

## All tests (unit + integration, real physics, the real Rerun SDK, the window under Xvfb, the
## web viewer in headless chromium, the Slurm job array on a one-node Slurm).
test: build browser-deps slurm-deps viewer
	DMP_IBVS_SLURM_REQUIRED=$$( [ "$$(id -u)" = 0 ] && echo 1 ) cargo test --release --locked --workspace $(CARGO_TEST_FLAGS)

## Speed of Experiment 1 headless with --save (see README "Speed"), how much detector noise
## reaches the commanded acceleration (README "Vision"), a sweep's throughput (README "Sweeps").
bench: build
	taskset -c 0 cargo bench --locked --bench realtime
	cargo bench --locked --bench accel_noise
	cargo bench --locked --bench sweep
	cargo bench --locked --bench controllers
	cargo bench --locked --bench snapshots
	$(MAKE) bench-speed

## Issue 28's figures beside their goals and beside the commit before the work (BASE=rev):
## Experiment 1 detected with --save on one core, watched live by `rerun --serve-grpc`, projected,
## and the free camera against ViSP's own 4-point IBVS.
bench-speed: bench-visp
	VISP_BIN=$(VISP_BIN) ./benches/speed.sh

## ViSP 3.5's 4-point IBVS on its simulated camera (benches/visp/ibvs_4pts.cpp), built against
## Debian's libvisp-dev (installed when missing): the reference of the free-camera figure.
VISP_BIN := $(CARGO_TARGET_DIR)/visp/ibvs_4pts
bench-visp:
	@$(MAKE) --no-print-directory install-debs PACKAGES="libvisp-dev g++ pkg-config"
	@$(MAKE) --no-print-directory $(VISP_BIN)

$(VISP_BIN): benches/visp/ibvs_4pts.cpp
	@mkdir -p $(dir $@)
	g++ -O2 $$(pkg-config --cflags visp) $< -o $@ $$(pkg-config --libs visp)

## ViSP 3.5's own servo laws from its 4-point benchmark (benches/visp/compare_laws.cpp), built
## against Debian's libvisp-dev: refreshes benches/visp/compare_laws.expected from ViSP, then
## checks the control crate's laws against it (git diff shows whether ViSP's output moved).
VISP_LAWS := $(CARGO_TARGET_DIR)/visp/compare_laws
visp-compare:
	@$(MAKE) --no-print-directory install-debs PACKAGES="libvisp-dev g++ pkg-config"
	@$(MAKE) --no-print-directory $(VISP_LAWS)
	$(VISP_LAWS) | grep '^case' >benches/visp/compare_laws.expected
	cargo test --release --locked -p dmp-ibvs-control --test visp_four_points -- --nocapture

$(VISP_LAWS): benches/visp/compare_laws.cpp
	@mkdir -p $(dir $@)
	g++ -O2 $$(pkg-config --cflags visp) $< -o $@ $$(pkg-config --libs visp)

## Regenerate the shipped demonstrations from their scenes (Experiment 1, behind the walls).
assets: build
	$(BIN) demo scenes/exp1.toml -o assets/exp1_demo.csv
	$(BIN) demo scenes/exp3_walls.toml -o assets/exp3_walls_demo.csv
	$(BIN) demo scenes/ur5e.toml -o assets/ur5e_demo.csv

## The paper's experiments and baselines: table, figures, recordings under out/report; the table
## and figures shown in the README are refreshed under docs/report.
report: build
	$(BIN) report -o out/report
	$(BIN) report -o docs/report --without-recordings
