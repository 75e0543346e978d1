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

# Quarantined from `make test`: the five tests where a simulated robot flies in wall-clock time
# (about 7 minutes alone on two cores, the exploring missions 3 minutes each; README, "Two commands").
test-flying: $(STAMP)
	$(PY) -m pytest -q -m flies tests

clean:
	rm -rf out .pytest_cache
