# The two commands of the README. Each sets up what is missing first.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test setup clean

$(STAMP): pyproject.toml constraints.txt scripts/bootstrap.sh scripts/make_detector_model.sh scripts/system_packages.sh
	VENV=$(VENV) scripts/bootstrap.sh

setup: $(STAMP)

demo: $(STAMP)
	$(PY) -m liftnav.cli demo --out out

# The tests where a simulated robot flies in wall-clock time run alone, after the rest: beside
# another stack on two cores their mapper fell seconds behind the body it maps (issue 32's note).
test: $(STAMP)
	$(VENV)/bin/ruff check liftnav services benchmarks tests
	$(PY) -m pytest -q -n 2 --dist loadgroup -m "not flies" tests
	$(PY) -m pytest -q -m flies tests

clean:
	rm -rf out .pytest_cache
