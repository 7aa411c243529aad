# Two commands on a fresh machine: `make demo` and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out/demo
EMU    ?= emu.toml

.PHONY: install browser lint test test-durations test-sitl demo sim-demo bench bench-sitl screenshot web-shot config-schema sync-configs clean

# Two installs, each with its stamp: what the tools need (the package with its [jsbsim] extra, for
# `make demo EMU=emu_jsbsim.toml`), and that plus what only the tests use (the [test] and [browser]
# extras and MAVProxy: pytest, the linters, real MAVLink peers, playwright; much the larger), in one
# pip run. make demo then make test adds the test tools; make test then make demo installs nothing.
# pip byte-compiles what it installs (a large part of the install's time). Kept: where
# PYTHONDONTWRITEBYTECODE is set nothing is compiled later, so with --no-compile every process
# compiled every module it imported from source, and make test got slower. For the same reason our
# own sources (an editable install: pip compiles none of them) are compiled once here, not in every
# process that imports them. The measurements: docs/performance.md, "make test's own time".
# The venv, when missing, with the two things a fresh machine may lack said plainly: Python >= 3.11,
# and venv's ensurepip (Debian and Ubuntu ship it apart, in python3-venv); a half-made .venv is removed.
MAKE_VENV = test -x $(BIN)/python || { \
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' \
	  || { echo "make: rps needs Python >= 3.11; $(PYTHON) is $$($(PYTHON) -V 2>&1) (make PYTHON=/path/to/python3.11 ...)"; exit 2; }; \
	$(PYTHON) -m venv $(VENV) \
	  || { rm -rf $(VENV); echo "make: '$(PYTHON) -m venv' failed; on Debian or Ubuntu: apt-get install python3-venv"; exit 2; }; }
BASE_STAMP := $(VENV)/.rps-installed-base
TEST_STAMP := $(VENV)/.rps-installed-test

$(BASE_STAMP): pyproject.toml
	@$(MAKE_VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[jsbsim,sim,campaign]'
	$(BIN)/python -m compileall -q -j 0 src
	@touch $(BASE_STAMP)

$(TEST_STAMP): pyproject.toml requirements-peers.txt
	@$(MAKE_VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,jsbsim,sim,campaign,browser]'
	$(BIN)/python -m pip install -q --no-deps -r requirements-peers.txt
	$(BIN)/python -m compileall -q -j 0 src
	@touch $(BASE_STAMP) $(TEST_STAMP)

# everything: the tools and what the tests need (make demo installs only the first)
install: $(TEST_STAMP)

# The one system package the tests use: a Chromium for the web-viewer test (Python's playwright
# drives it; it is installed by make install). Installs Debian's chromium with apt-get when no
# chromium is on PATH (as root, or with sudo); says how otherwise. Without it that test skips.
browser:
	@if command -v chromium >/dev/null || command -v chromium-browser >/dev/null; then \
	  echo "make browser: $$(command -v chromium || command -v chromium-browser) is there"; \
	elif command -v apt-get >/dev/null; then \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  echo "make browser: installing Debian's chromium ($$SUDO apt-get install chromium)"; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium >/dev/null; \
	  chromium --version; \
	else \
	  echo "make browser: no apt-get here; install a Chromium and put it on PATH (or set CHROMIUM=/path)"; exit 2; \
	fi

# The SITL flights (tests/sitl) run too when ARDUPLANE_BIN / ARDUPLANE_DEFAULTS are set; they
# skip with the reason otherwise (../shared/sitl/README.md builds ArduPlane SITL).
# Two workers (pytest-xdist), one test file per worker at a time: a file's live flights and its
# module fixtures stay together, and two files run side by side, handed out in the order of
# tests/conftest.py (the long files first; --no-loadscope-reorder: not xdist's most-tests-first).
# Then, alone, what loads the machine itself or measures its timing (the 100 000-datagram flood,
# the live flights that measure delays; marker "exclusive") and the SITL flights. WORKERS=1 runs the first part in turn too.
# The second part runs even when the first failed (its tests are others: a user should see them),
# and the last line counts both parts (each pytest writes its summary words to RPS_TEST_COUNTS,
# tests/conftest.py); make's status is non-zero when either part failed.
# A quick step before both parts: ruff (pyflakes and pycodestyle, [tool.ruff] in pyproject.toml) on
# everything, mypy on the pure cores ([tool.mypy]); make lint runs that step alone. A lint failure
# fails make test too, after the tests have run: the tests' verdict is worth seeing either way.
LINT = $(BIN)/ruff check --quiet . && $(BIN)/mypy --no-error-summary
WORKERS ?= 2
PART1 = $(BIN)/python -m pytest -q -n $(WORKERS) --dist loadfile --no-loadscope-reorder -m "not exclusive and not sitl"
PART2 = $(BIN)/python -m pytest -q -m "exclusive or sitl"
COUNTS = out/make-test
lint: $(TEST_STAMP)
	$(LINT)

test: $(TEST_STAMP)
	@mkdir -p $(COUNTS); rm -f $(COUNTS)/part1 $(COUNTS)/part2 $(COUNTS)/part*-durations.json; \
	echo '$(LINT)'; $(LINT); s0=$$?; \
	echo '$(PART1)'; RPS_TEST_COUNTS=$(COUNTS)/part1 RPS_TEST_DURATIONS=$(COUNTS)/part1-durations.json $(PART1); s1=$$?; \
	echo '$(PART2)'; RPS_TEST_COUNTS=$(COUNTS)/part2 RPS_TEST_DURATIONS=$(COUNTS)/part2-durations.json $(PART2); s2=$$?; \
	c1=$$(cat $(COUNTS)/part1 2>/dev/null || echo "no summary, pytest exit $$s1"); \
	c2=$$(cat $(COUNTS)/part2 2>/dev/null || echo "no summary, pytest exit $$s2"); \
	if [ $$s0 -eq 0 ]; then c0=clean; else c0="FAILED (make lint)"; fi; \
	if [ $$s0 -eq 0 ] && [ $$s1 -eq 0 ] && [ $$s2 -eq 0 ]; then verdict=passed; else verdict=FAILED; fi; \
	echo "make test: lint: $$c0; part 1: $$c1; part 2: $$c2 — $$verdict"; \
	[ $$verdict = passed ]

# tests/durations.json (the order of make test's files, tests/conftest.py) from the last make test's records
test-durations:
	$(PYTHON) -m tools.test_durations $(COUNTS)/part1-durations.json $(COUNTS)/part2-durations.json

# Only the ArduPlane SITL flights (needs ARDUPLANE_BIN, ARDUPLANE_DEFAULTS and root for unshare -n)
test-sitl: $(TEST_STAMP)
	$(BIN)/python -m pytest -q -m sitl tests/sitl

demo: $(BASE_STAMP)
	$(BIN)/python -m rps_vehicle_emu.demo --out $(OUT) --emu-config $(EMU)

sim-demo: $(BASE_STAMP)
	$(BIN)/rps-sim configs/case2.toml --out out/sim-case2

bench: $(BASE_STAMP)
	$(BIN)/python bench/sim_speed.py
	$(BIN)/python bench/cas_fit.py

# The SITL flights behind docs/real-autopilot.md (figures + numbers); needs SITL as test-sitl does
bench-sitl: $(TEST_STAMP)
	$(BIN)/python bench/sitl_flights.py --out out/bench-sitl

# Renders the demo's recording in the Rerun viewer, headless, into $(SHOT) (default out/demo/, so
# the tracked docs/img/quickened_display.png changes only when asked: make screenshot
# SHOT=docs/img/quickened_display.png). Needs Mesa's software Vulkan: it says how, it installs nothing.
SHOT ?= $(OUT)/quickened_display.png
screenshot: $(BASE_STAMP)
	@test -f $(OUT)/run.rrd || $(MAKE) demo
	@test -f /usr/share/vulkan/icd.d/lvp_icd.x86_64.json || \
	  (echo "make screenshot: needs Mesa's software Vulkan (Debian/Ubuntu: sudo apt-get install mesa-vulkan-drivers)"; exit 2)
	$(BIN)/python -m tools.screenshot $(OUT)/run.rrd $(SHOT) --crops

# A live flight's web viewer in headless Chromium (pip install -e '.[browser]' and a Chromium,
# e.g. Debian's apt-get install chromium); refreshes docs/img/web_viewer.png
web-shot: $(TEST_STAMP)
	$(BIN)/python -m tools.web_viewer_shot --out docs/img/web_viewer.png

# The JSON Schema of every config file kind, from the models (docs/configuration.md)
config-schema: $(BASE_STAMP)
	$(BIN)/python -m rps_sim.config_schema --out docs/config-schema

# The packaged copies of configs/ (the defaults when --config is absent); a test checks they match
sync-configs:
	$(PYTHON) -m tools.sync_configs

clean:
	rm -rf out .pytest_cache .ruff_cache .mypy_cache
