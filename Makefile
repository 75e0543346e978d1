# The two commands of the README. Each sets up what is missing first.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-flying setup clean

$(STAMP): pyproject.toml constraints.txt scripts/bootstrap.sh scripts/make_detector_model.sh scripts/system_packages.sh
	VENV=$(VENV) scripts/bootstrap.sh

setup: $(STAMP)

demo: $(STAMP)
	$(PY) -m liftnav_tools.cli demo --out out

test: $(STAMP)
	$(VENV)/bin/ruff check liftnav liftnav_tools services benchmarks tests
	$(PY) -m pytest -q -n 2 --dist loadgroup -m "not flies" tests

# Quarantined from `make test`: the five tests where a simulated robot flies in wall-clock time.
# On two cores they failed in 2 of 3 fresh-clone runs, even alone (the mapper falls behind the body
# it maps and newer maps show obstacles beside the robot that are not there); run them with this
# until that is fixed (README, "Two commands").
test-flying: $(STAMP)
	$(PY) -m pytest -q -m flies tests

clean:
	rm -rf out .pytest_cache
