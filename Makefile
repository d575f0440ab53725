# One-stop set-up for a fresh machine (Python 3.11 + Rust toolchain, no GPU).
#   make train-eval   set up, train P-RL on the paper config, evaluate it
#   make test         set up, run every test (cargo test + pytest)
# Each clone gets its own virtual environment (.venv in the clone), so two
# clones never run each other's code. The environment is built with uv, which
# keeps one package cache per machine (~/.cache/uv) and links installs from
# it: torch (a multi-GB wheel) is downloaded once per machine, not per clone.

VENV     ?= .venv
PYTHON   ?= python3
PY       := $(VENV)/bin/python
POLICY   ?= prl
CONFIG   ?= paper
SEED     ?= 0
RUN      ?= runs/$(POLICY)-$(CONFIG)-seed$(SEED)
STAMP    := $(VENV)/.prl_rs-deps
# uv from PATH if there is one, else from the base interpreter (installed on first use).
UV       := $(shell command -v uv 2>/dev/null || echo "$(PYTHON) -m uv")
EXTRAS   := --extra train --extra dev --extra sweep

.PHONY: venv develop check-env test test-rust test-python train-eval demo bench lint wheel wheel-check clean

# Dependencies are (re)installed only when pyproject.toml changes.
$(STAMP): pyproject.toml
	@$(UV) --version >/dev/null 2>&1 || $(PYTHON) -m pip install -q uv
	test -x $(PY) || $(UV) venv -q --python $(PYTHON) $(VENV)
	$(UV) pip install -q --python $(PY) "maturin>=1.9,<2" -r pyproject.toml $(EXTRAS)
	touch $(STAMP)

venv: $(STAMP)

# Build the Rust extension into this clone's venv (release: the simulator is the hot loop).
# The build is abi3 (_crowdsim.abi3.so); an older per-interpreter build left beside it
# (_crowdsim.cpython-*.so) would shadow it, since CPython prefers that name, so it goes.
develop: venv
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin develop --release -q
	rm -f python/prl_rs/_crowdsim.cpython-*.so
	@$(MAKE) -s check-env

# The venv must import this clone's package, not another checkout's, and the extension
# must be the only build of it there.
check-env:
	@$(PY) -c "import pathlib, sys, prl_rs; here = pathlib.Path('python').resolve(); \
	pkg = pathlib.Path(prl_rs.__file__).resolve(); \
	sys.exit(0 if here in pkg.parents else f'$(PY) imports prl_rs from {pkg}, not from {here}')"
	@$(PY) -c "import pathlib, sys, prl_rs._crowdsim as c; so = pathlib.Path(c.__file__); \
	builds = sorted(p.name for p in so.parent.glob('_crowdsim.*.so')); \
	sys.exit(0 if len(builds) == 1 else f'{so.parent} holds several builds {builds} and Python loads {so.name}: delete the stale one')"

# The property tests (proptest) draw from a fixed seed here, so that a test run is the same
# on every machine; `cargo test` alone (or PROPTEST_RNG_SEED=<n> make test) explores new
# inputs, and a failure it finds is kept in tests/*.proptest-regressions.
PROPTEST_RNG_SEED ?= 12

test-rust:
	PROPTEST_RNG_SEED=$(PROPTEST_RNG_SEED) cargo test

test-python: develop
	$(PY) -m pytest -q

test: test-rust test-python

train-eval: develop
	$(PY) -m prl_rs.train --policy $(POLICY) --config $(CONFIG) --seed $(SEED) --out $(RUN) --resume
	$(PY) -m prl_rs.evaluate --run $(RUN)

# The shipped P-RL (seed 0 of the Table 1 sweep) on the 500 test cases, and one episode as a GIF.
DEMO_MODEL ?= prl-static
demo: develop
	$(PY) -m prl_rs.evaluate --model $(DEMO_MODEL) --out runs/demo-$(DEMO_MODEL)
	$(PY) -m prl_rs.evaluate --model $(DEMO_MODEL) --render 1 --out runs/demo-$(DEMO_MODEL)/case0001.gif

bench: develop
	cargo bench -p crowdsim -- --warm-up-time 1 --measurement-time 3
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_train.py

lint:
	cargo fmt --all -- --check
	cargo clippy -p crowdsim --all-targets -- -D warnings
	$(VENV)/bin/ruff check python tests benchmarks

# One abi3 wheel (CPython >= 3.11, any later version too) into $(DIST)/.
DIST          ?= dist
WHEEL_PYTHONS ?= $(PYTHON)
wheel: venv
	$(VENV)/bin/maturin build --release -o $(DIST)

# The wheel works outside this clone: build it afresh, install it with uv into a clean
# venv per interpreter in WHEEL_PYTHONS (runtime dependencies only, no torch, no source
# tree) and run a 20-case ORCA evaluation there. WHEEL_PYTHONS="3.11 3.13" (uv finds or
# downloads each) checks that one wheel serves several versions.
wheel-check: venv
	@set -e; tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; \
	$(VENV)/bin/maturin build --release -o "$$tmp/dist"; \
	for py in $(WHEEL_PYTHONS); do \
	  rm -rf "$$tmp/venv" "$$tmp/eval"; \
	  $(UV) venv -q --python "$$py" "$$tmp/venv"; \
	  $(UV) pip install -q --python "$$tmp/venv/bin/python" "$$tmp"/dist/*.whl; \
	  cd "$$tmp"; \
	  venv/bin/python -m prl_rs.evaluate --policy orca --cases 20 --out eval > /dev/null; \
	  venv/bin/python -c "import csv, sys, prl_rs._crowdsim as c; \
	    assert c.__file__.startswith('$$tmp/venv/') and c.__file__.endswith('.abi3.so'), c.__file__; \
	    n = len(list(csv.DictReader(open('eval/episodes.csv')))); assert n == 20, n; \
	    print(f'wheel-check: Python {sys.version.split()[0]}: {n} ORCA episodes from', c.__file__.rsplit('/', 1)[-1])"; \
	  cd - > /dev/null; \
	done

clean:
	cargo clean
