# Two entry points on a fresh machine: `make test` and `make train`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup test test-slow lint train docs bench bench-steering bench-quick clean

setup: $(STAMP)

# torch==2.13.0 first: a CPU build of it lies on this machine's disk; an unpinned torch
# (pulled by stable-baselines3) would download a multi-GB CUDA build.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e '.[dev]'
	@# Debian's packages for two tests, as root: headless Chromium (the built site opened in a
	@# browser) and a PostgreSQL server (a tuning study on it, started by the test itself);
	@# without them those tests are skipped and say why
	@{ command -v chromium >/dev/null 2>&1 && ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; } \
		|| { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 \
		&& (apt-get update -qq && apt-get install -y -qq chromium postgresql) >/dev/null 2>&1; } \
		|| echo "setup: Chromium or PostgreSQL not installed (apt-get install chromium postgresql); their tests will be skipped"
	@# compile every kernel now (numba caches them), so that train and test start warm
	$(PY) -m rover_gym.warmup
	touch $(STAMP)

# two worker processes (pytest-xdist): the tests are independent, and the machine's two
# cores then both run them
test: $(STAMP)
	$(PY) -m pytest -q -n 2 --durations=15

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow
	HYPOTHESIS_PROFILE=slow $(PY) -m pytest -q -n 2 -m property

lint: $(STAMP)
	$(VENV)/bin/ruff check rover_gym agents tests benchmarks train.py
	$(VENV)/bin/ruff format --check rover_gym agents tests benchmarks train.py

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

train: $(STAMP)
	$(PY) train.py

bench: $(STAMP)
	$(PY) -m benchmarks.physics

bench-steering: $(STAMP)
	$(PY) -m benchmarks.steering

bench-quick: $(STAMP)
	$(PY) -m benchmarks.steering --quick

clean:
	rm -rf $(VENV) build site *.egg-info
