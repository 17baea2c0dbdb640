# Two commands on a fresh machine (see README):
#   make run    create .venv, install everything, run the main job: the ROS 2 graph of the
#               default scenario, every node its own process, at RATE x real time
#   make test   install (if needed) and run the whole test suite (make test-fast: no graphs)
#   make lint   ruff over the tree (ruff.toml), mypy over the pure cores (mypy.ini)
VENV      ?= .venv
SCENARIO  ?= 6.2a
RATE      ?= 2
BAG_RATE  ?= 1.5
PYTHON    ?= python3
PACKAGES  := los_interfaces_py los_target_sim los_robot_sim los_observer
SOURCES   := $(shell find $(PACKAGES) -type f -not -path '*/__pycache__/*' -not -path '*/build/*' \
                                      -not -path '*.egg-info*' 2>/dev/null)

# DDS traffic stays on this machine unless the caller says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.DEFAULT_GOAL := run
.PHONY: run offline test test-fast lint install clean bags

# What mypy checks: the pure cores and the simulation (what they import is followed).
MYPY_PATH  := los_interfaces_py:los_target_sim:los_robot_sim:los_observer
MYPY_FILES := los_interfaces_py/los_interfaces_py/timebase.py \
              los_interfaces_py/los_interfaces_py/lockstep.py \
              los_interfaces_py/los_interfaces_py/allow_list.py \
              los_interfaces_py/los_interfaces_py/measurement.py \
              los_interfaces_py/los_interfaces_py/scenario.py \
              los_interfaces_py/los_interfaces_py/settings.py \
              los_interfaces_py/los_interfaces_py/params.py \
              los_interfaces_py/los_interfaces_py/family \
              los_interfaces_py/los_interfaces_py/scenario_cli.py \
              los_target_sim/los_target_sim/core los_robot_sim/los_robot_sim/core \
              los_observer/los_observer/observer/core los_observer/los_observer/simulation \
              los_observer/los_observer/reporting.py \
              los_observer/los_observer/evaluation/estimation.py \
              los_observer/los_observer/evaluation/cases.py \
              los_observer/los_observer/evaluation/sweep.py

offline: install
	$(VENV)/bin/los_offline_sim $(SCENARIO)

run: install
	PATH="$(abspath $(VENV))/bin:$$PATH" $(VENV)/bin/los_graph $(SCENARIO) --rate $(RATE)

# The suite in two passes: every test not marked serial on TEST_WORKERS pytest-xdist workers
# (each its own slice of ROS domain ids; tests sharing a module fixture on one worker), then the serial
# ones (pytest.ini: about wall time or load) alone; both always run, then the 20 slowest of
# both. test-fast: the unit and offline tiers only (no ROS graph, no colcon build).
TEST_WORKERS ?= 2
TEST_ENV      = PATH="$(abspath $(VENV))/bin:$$PATH" LOS_TEST_DURATIONS="$(abspath $(VENV))/durations.tsv"
PARALLEL      = $(if $(filter-out 0 1,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadgroup)
FAST_TESTS    = tests/unit tests/offline tests/test_workspace_layout.py

test: install
	@rm -f $(VENV)/durations.tsv; status=0; \
	$(TEST_ENV) $(VENV)/bin/pytest $(PARALLEL) -m "not serial" || status=1; \
	$(TEST_ENV) $(VENV)/bin/pytest -m serial || status=1; \
	$(VENV)/bin/python tests/slowest.py $(VENV)/durations.tsv 20; \
	exit $$status

test-fast: install
	@rm -f $(VENV)/durations.tsv; status=0; \
	$(TEST_ENV) $(VENV)/bin/pytest $(PARALLEL) -m "not build" $(FAST_TESTS) || status=1; \
	$(VENV)/bin/python tests/slowest.py $(VENV)/durations.tsv 20; \
	exit $$status

# Both checks always run (each reports in full); the target fails if either failed.
lint: $(VENV)/.requirements-installed
	@status=0; \
	$(VENV)/bin/ruff check || status=1; \
	MYPYPATH=$(MYPY_PATH) $(VENV)/bin/mypy --config-file mypy.ini $(MYPY_FILES) || status=1; \
	exit $$status

install: $(VENV)/.packages-installed

# Re-record the committed bags (bags/README.md): one graph run per paper scenario.
bags: install
	PATH="$(abspath $(VENV))/bin:$$PATH" bags/record.sh $(BAG_RATE)

$(VENV)/.requirements-installed: requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -r requirements.txt
	touch $@

# A regular (non-editable) install: it also puts each package's data files (ament index
# marker, package.xml, scenarios) under $(VENV)/share, as colcon does under install/.
$(VENV)/.packages-installed: $(VENV)/.requirements-installed $(SOURCES)
	$(VENV)/bin/pip install --quiet --no-deps --no-build-isolation --force-reinstall $(addprefix ./,$(PACKAGES))
	rm -rf $(addsuffix /build,$(PACKAGES)) $(addsuffix /*.egg-info,$(PACKAGES))
	touch $@

clean:
	rm -rf $(VENV) $(addsuffix /build,$(PACKAGES)) runs build install log
