# The README's commands. `make run` and `make test` set up .venv on a fresh machine themselves.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test lint figures docs-figures bench clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

## The main job: the paper's section V hitting experiment from its config (batting averages,
## 1000 trials, figures and the meshcat scene in results/paper_hitting/).
run: $(STAMP)
	$(VENV)/bin/sfcore run configs/paper_hitting.toml

## The test suite.
test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest --nbmake tests notebooks

lint: $(STAMP)
	$(VENV)/bin/ruff check sfcore tests benchmarks
	$(VENV)/bin/mypy sfcore

## The paper's figures and the meshcat scene (results/figures); `make docs-figures` refreshes the README's.
figures: $(STAMP)
	$(VENV)/bin/sfcore figures --out results/figures

docs-figures: $(STAMP)
	$(VENV)/bin/sfcore figures --out results/docs-figures --no-html
	mkdir -p docs/figures && cp results/docs-figures/*.png docs/figures/

bench: $(STAMP)
	$(PY) benchmarks/bench_monte_carlo.py
	$(PY) benchmarks/bench_prediction.py

clean:
	rm -rf $(VENV) results .pytest_cache
