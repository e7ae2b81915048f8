# gaitopt: `make gait` (the main job) and `make test` each run `make install`
# first when needed; it creates .venv/ here and installs gaitopt with its test extra.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test gait bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[test]"
	touch $(STAMP)

test: install
	$(BIN)/python -m pytest -q

gait: install
	mkdir -p results/gait
	$(BIN)/gaitopt simulate problems/goswami.toml --steps 100 \
	    --csv results/gait/goswami_steps.csv --json > results/gait/goswami_steps.json
	@echo "wrote results/gait/goswami_steps.csv and results/gait/goswami_steps.json"

bench: install
	$(BIN)/gaitopt bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
