# Two commands on a fresh machine: `make demo` and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.rps-installed
OUT    ?= out/demo

.PHONY: install test demo sim-demo bench clean

$(STAMP): pyproject.toml requirements-peers.txt
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	$(BIN)/python -m pip install -q --no-deps -r requirements-peers.txt
	@touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	$(BIN)/python -m rps_vehicle_emu.demo --out $(OUT)

sim-demo: $(STAMP)
	$(BIN)/rps-sim configs/case2.toml --out out/sim-case2

bench: $(STAMP)
	$(BIN)/python bench/sim_speed.py
	$(BIN)/python bench/cas_fit.py

clean:
	rm -rf out .pytest_cache
