# dmapf -- make setup | run | test | bench | bench-quick | bench-scale | bench-crowded | render
# Everything installs into .venv; only python3 is needed.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
EXAMPLE ?= instances/figure2.lp

.PHONY: setup constraints run test test-fast bench bench-quick bench-scale bench-crowded render clean

setup: $(STAMP)

# Exact versions of everything installed (and of the build backend) come from
# constraints.txt; pyproject.toml only states compatible ranges.  The wheel has
# no `clingo` script (it would replace a conda clingo); the repository's own
# venv gets .venv/bin/clingo as a link to dmapf-clingo, for `clingo main.lp`.
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -c constraints.txt --upgrade pip setuptools
	$(BIN)/python -m pip install --quiet -c constraints.txt --build-constraint constraints.txt -e '.[test]'
	ln -sf dmapf-clingo $(BIN)/clingo
	touch $(STAMP)

# new pins: the newest releases within pyproject.toml's ranges, installed into a
# scratch venv without constraints and frozen (the header of the old file kept)
constraints:
	rm -rf .venv-pins && $(PYTHON) -m venv .venv-pins
	.venv-pins/bin/python -m pip install --quiet --upgrade pip setuptools
	.venv-pins/bin/python -m pip install --quiet '.[test]'
	{ grep '^#' constraints.txt; .venv-pins/bin/python -m pip freeze --all --exclude dmapf; } > constraints.txt.new
	mv constraints.txt.new constraints.txt
	rm -rf .venv-pins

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
# resumable CSV; SCALE_ROWS to narrow it, SCALE_LIMIT seconds per row
SCALE_LIMIT ?= 600
bench-scale: setup
	$(BIN)/dmapf-bench-scale --limit $(SCALE_LIMIT) $(if $(SCALE_ROWS),--rows '$(SCALE_ROWS)') \
		--out bench-results/scale.csv --plot bench-results/scale.png

# issue 16: the crowded regime (dense grids, the seed-like family, the warehouse with joiners);
# resumable CSV; instances cached in bench-results/crowded-instances; CROWDED_ROWS/CROWDED_LIMIT to narrow it
CROWDED_LIMIT ?= 60
bench-crowded: setup
	$(BIN)/python -m dmapf.bench_crowded --limit $(CROWDED_LIMIT) $(if $(CROWDED_ROWS),--rows '$(CROWDED_ROWS)') \
		--out bench-results/crowded.csv --plot bench-results/crowded.png

render: setup
	mkdir -p out
	$(BIN)/dmapf $(EXAMPLE) --out out/example.lp; $(SOLVED)
	$(BIN)/dmapf-render $(EXAMPLE) out/example.lp --png out/example.png --svg out/example.svg --html out/example.html

clean:
	rm -rf $(VENV) .venv-pins out bench-results *.egg-info build
