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

# Solve the periodic gait of every shipped problem: results/gait/<name>.json and .png
gait: install
	@mkdir -p results/gait; status=0; \
	for problem in problems/*.toml; do \
	    name=$$(basename $$problem .toml); \
	    if $(BIN)/gaitopt solve $$problem --json --plot results/gait/$$name.png > results/gait/$$name.json; \
	    then echo "solved $$problem -> results/gait/$$name.json, $$name.png"; \
	    else echo "FAILED $$problem (see results/gait/$$name.json)"; status=1; fi; \
	done; exit $$status

bench: install
	$(BIN)/gaitopt bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
