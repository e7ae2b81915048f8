# gaitopt: `make gait` (the main job) and `make test` each run `make install`
# first when needed; it creates .venv/ here and installs gaitopt with its test extra.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test gait bench clean examples figures-ch3 figures-ch4 figures-ch5 critical-values regions powered sweeps pivots pivots-disk pivots-walker pivots-cost animation

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[test]"
	@# An editable install writes no bytecode, and with PYTHONDONTWRITEBYTECODE set (as here)
	@# every new process compiled gaitopt's modules again (0.1-0.15 s of a cold command)
	$(BIN)/python -m compileall -q gaitopt
	touch $(STAMP)

# pytest-xdist workers: JOBS=2 for the 2 cores here (`make test JOBS=auto` uses every core, JOBS=0 runs serially)
JOBS ?= 2
test: install
	$(BIN)/python -m pytest -q -n $(JOBS)

# The walker walking, for the README and tutorial 1 (results/animations/): the mid amputee's
# stride on its roll-over feet as a small GIF, and its phase plane beside the walker's snapshot
animation: install
	@mkdir -p results/animations
	$(BIN)/gaitopt animate problems/amputee_mid.toml --steps 4 --fps 15 --dpi 90 --out results/animations/amputee_mid.gif
	$(BIN)/gaitopt solve problems/amputee_mid.toml --plot results/animations/amputee_mid_snapshot.png

# Solve the periodic gait of every shipped problem: results/gait/<name>.json and .png
gait: install
	@mkdir -p results/gait; status=0; \
	for problem in problems/*.toml; do \
	    name=$$(basename $$problem .toml); \
	    if $(BIN)/gaitopt solve $$problem --json --plot results/gait/$$name.png > results/gait/$$name.json; \
	    then echo "solved $$problem -> results/gait/$$name.json, $$name.png"; \
	    else echo "FAILED $$problem (see results/gait/$$name.json)"; status=1; fi; \
	done; exit $$status

# The pivot model against exact rolling (results/pivots/: CSV, PNG, REPORT.md)
pivots-disk: install
	$(BIN)/gaitopt pivot-study disk --out results/pivots

pivots-walker: install
	$(BIN)/gaitopt pivot-study walker --out results/pivots

pivots-cost: install
	$(BIN)/gaitopt pivot-study cost --out results/pivots

pivots: pivots-disk pivots-walker pivots-cost
	$(BIN)/gaitopt pivot-study report --out results/pivots

# The thesis' Chapter 3 figure set by continuation (results/ch3/: PNG, CSV, REPORT.md)
figures-ch3: install
	$(BIN)/gaitopt figures-ch3 --out results/ch3

# Chapter 3's critical values with both contact models, every foot length and reading of delta
# (results/ch3/critical/), and the table of causes in results/ch3/REPORT.md
critical-values: install
	$(BIN)/gaitopt critical-values --out results/ch3/critical
	$(BIN)/gaitopt figures-ch3 --report-only --out results/ch3

figures-ch4: install
	$(BIN)/gaitopt figures-ch4 --out results/ch4

figures-ch5: install
	$(BIN)/gaitopt figures-ch5 --out results/ch5

# Powered walking against Kuo (2002) (results/powered/: CSV, PNG, REPORT.md)
powered: install
	$(BIN)/gaitopt powered-study --out results/powered

# Stability regions in two parameters (results/regions/: CSV, PNG, REPORT.md)
regions: install
	$(BIN)/gaitopt stability-regions --out results/regions

sweeps: install
	$(BIN)/gaitopt sweep problems/sweeps/population.toml --out results/sweeps/population
	$(BIN)/gaitopt sweep-report results/sweeps/population --out results/sweeps

# The tutorials' scripts (docs/tutorials), full runs: their output and figures in results/examples/
examples: install
	@for script in examples/[0-9][0-9]_*.py; do \
	    echo "== $$script"; $(BIN)/python $$script --out results/examples || exit 1; \
	done

bench: install
	$(BIN)/gaitopt bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
