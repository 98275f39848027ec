# PixelLoop-Bench. `make setup` once, then `make eval` (the benchmark) or `make test`.
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
RUN     := $(BIN)/pixelloop-bench
TORCH   := torch==2.13.0
# options passed to `pixelloop-bench eval`, e.g. make eval EVAL_ARGS="--scenes bench_0"
EVAL_ARGS ?=

.PHONY: setup test smoke bench eval lint format pictures clean-cache

setup:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet $(TORCH)
	$(BIN)/pip install --quiet -e '.[dev,pinned]'
	@$(BIN)/python -c "import torch, pixelloop_bench; print('torch', torch.__version__, '- pixelloop_bench', pixelloop_bench.__version__)"

test:
	$(BIN)/pytest -q --durations=15

smoke:
	$(RUN) smoke

bench:
	$(RUN) bench --out results/bench.md

eval:
	$(RUN) eval $(EVAL_ARGS)

pictures:
	$(RUN) scene-pictures --split benchmark --out results/scenes

lint:
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format:
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean-cache:
	rm -rf "$${PIXELLOOP_BENCH_CACHE:-$${XDG_CACHE_HOME:-$$HOME/.cache}/pixelloop-bench}"
