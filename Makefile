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

test: $(STAMP)
	$(VENV)/bin/ruff check liftnav services benchmarks tests
	$(PY) -m pytest -q -n 2 --dist loadgroup tests

clean:
	rm -rf out .pytest_cache
