# dmapf -- make setup | run | test | bench | bench-quick | bench-scale | render
# Everything installs into .venv; only python3 is needed.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
EXAMPLE ?= instances/figure2.lp

.PHONY: setup run test test-fast bench bench-quick bench-scale render clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# dmapf exits 10 (solved) or 30 (solved, optimal): both are success here
SOLVED = code=$$?; [ $$code -eq 10 ] || [ $$code -eq 30 ]

run: setup
	$(BIN)/dmapf $(EXAMPLE) --trace; $(SOLVED)

test: setup
	$(BIN)/python -m pytest -q
	$(MAKE) bench-quick

test-fast: setup
	$(BIN)/python -m pytest -q -x

bench: setup
	$(BIN)/dmapf-bench run --out bench-results/table1.csv --plot bench-results/table1.png

bench-quick: setup
	$(BIN)/dmapf-bench run --quick --out bench-results/quick.csv --plot bench-results/quick.png

# issue 14: MovingAI maps with hundreds of agents; needs ../shared/benchmarks; LaCAM3 side by side if $LACAM3 is set;
# --stagger-arrivals: the online streams repeat a start cell at one time, which dmapf refuses (column arrivals_delayed)
bench-scale: setup
	$(BIN)/dmapf-bench-scale --out bench-results/scale.csv --plot bench-results/scale.png --stagger-arrivals

render: setup
	mkdir -p out
	$(BIN)/dmapf $(EXAMPLE) --out out/example.lp; $(SOLVED)
	$(BIN)/dmapf-render $(EXAMPLE) out/example.lp --png out/example.png --svg out/example.svg --html out/example.html

clean:
	rm -rf $(VENV) out bench-results *.egg-info
