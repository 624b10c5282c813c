# pitch_sim: `make demo` and `make test` bootstrap what is missing, then run.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV_STAMP := .venv/.pitch_sim_requirements.sha256
WS_STAMP := ros2_ws/install/.pitch_sim_build_stamp
# What a rebuild of the workspace depends on. Python sources are symlinked (--symlink-install),
# so editing a module needs no rebuild; adding a console script or a message does.
WS_INPUTS := $(shell find src -name package.xml -o -name CMakeLists.txt -o -name '*.msg' \
               -o -name setup.py -o -name setup.cfg -o -name '*.launch.py' -o -path '*/config/*.yaml' 2>/dev/null)
PYTEST_ARGS ?=

.PHONY: build venv demo test unit bench clean help
help:
	@echo "make demo   # bootstrap, then run the braking scenario live through the node graph"
	@echo "make test   # bootstrap, then the whole test suite"
	@echo "make build  # bootstrap only (.venv from requirements.txt, colcon build of ros2_ws)"
	@echo "make bench  # run every benchmark and rewrite docs/BENCHMARKS.md"

venv: $(VENV_STAMP)
$(VENV_STAMP): requirements.txt scripts/bootstrap_venv.sh scripts/fix_ros_wheels.py
	@bash scripts/bootstrap_venv.sh $(PYTHON)

build: $(WS_STAMP)
$(WS_STAMP): $(VENV_STAMP) $(WS_INPUTS) scripts/build_ws.sh
	@bash scripts/build_ws.sh
	@touch $@

demo: build
	@bash scripts/demo.sh

test: build
	@source setup.sh && python -m pytest $(PYTEST_ARGS)

bench: build
	@source setup.sh && bash bench/run_all

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
