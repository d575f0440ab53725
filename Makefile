# One-stop set-up for a fresh machine (Python 3.11 + Rust toolchain, no GPU).
#   make train-eval   set up, train P-RL on the paper config, evaluate it
#   make test         set up, run every test (cargo test + pytest)
# The virtual environment lives outside the clone so that torch (a multi-GB
# wheel) is downloaded once per machine and reused by later clones and CI runs.

VENV     ?= $(HOME)/.cache/prl_rs/venv
PYTHON   ?= python3
PY       := $(VENV)/bin/python
POLICY   ?= prl
CONFIG   ?= paper
SEED     ?= 0
RUN      ?= runs/$(POLICY)-$(CONFIG)-seed$(SEED)
STAMP    := $(VENV)/.prl_rs-deps

.PHONY: venv develop test test-rust test-python train-eval demo bench lint clean

# Dependencies are (re)installed only when pyproject.toml changes.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "maturin>=1.9,<2" "torch>=2.2" numpy "gymnasium>=1.0" rich tensorboard matplotlib pillow tomli-w pytest ruff
	touch $(STAMP)

venv: $(STAMP)

# Build the Rust extension into the venv (release: the simulator is the hot loop).
develop: venv
	VIRTUAL_ENV=$(VENV) PATH=$(VENV)/bin:$$PATH $(VENV)/bin/maturin develop --release -q

test-rust:
	cargo test

test-python: develop
	$(PY) -m pytest -q

test: test-rust test-python

train-eval: develop
	$(PY) -m prl_rs.train --policy $(POLICY) --config $(CONFIG) --seed $(SEED) --out $(RUN) --resume
	$(PY) -m prl_rs.evaluate --run $(RUN)

demo: develop
	$(PY) -m prl_rs.evaluate --policy orca --cases 100

bench: develop
	cargo bench -p crowdsim -- --warm-up-time 1 --measurement-time 3
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_train.py

lint:
	cargo fmt --all -- --check
	cargo clippy -p crowdsim --all-targets -- -D warnings
	$(VENV)/bin/ruff check python tests benchmarks

clean:
	cargo clean
