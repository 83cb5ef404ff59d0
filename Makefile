# The two commands of the README. Each does all the set-up a fresh machine needs.
#   make run    build every dataset in params.yaml (the demo building by default) with dvc repro
#   make test   run the test suite
.PHONY: run test setup bench lock clean-venv

VENV := .venv
STAMP := $(VENV)/.installed
# dvc.yaml's commands call `python`: it must be the environment's
export PATH := $(CURDIR)/$(VENV)/bin:$(PATH)

run: setup
	$(VENV)/bin/dvc repro

# two workers, one file each at a time: the pipeline-long reproduction runs beside the rest
test: setup
	$(VENV)/bin/python -m pytest -q -n 2 --dist loadfile

setup: $(STAMP)

$(STAMP): pyproject.toml requirements.lock scripts/setup.sh
	./scripts/setup.sh

# speed and accuracy targets, measured on data the pipeline never trained or tuned on
bench: setup
	$(VENV)/bin/python benchmarks/bench_preprocess.py
	$(VENV)/bin/python benchmarks/bench_fit_scaling.py
	# the classifier of this working tree, in the DVC cache the benchmarks' scratch projects share
	$(VENV)/bin/dvc repro train_classifier
	$(VENV)/bin/python benchmarks/bench_buildings.py
	$(VENV)/bin/python benchmarks/bench_matrix.py
	$(VENV)/bin/python benchmarks/bench_speed.py
	$(VENV)/bin/python benchmarks/bench_real.py

# re-resolve the pinned dependency set (requirements.lock) from pyproject.toml's ranges
lock:
	./scripts/lock.sh

clean-venv:
	rm -rf $(VENV)
