# The two commands a new machine needs: `make reproduce` and `make test`.
# Both run `setup` first, which installs what is missing and is quick when all is there.
PROFILE ?= quick
# local: background jobs on this machine; slurm: array jobs on a Slurm cluster (README).
ENGINE ?= local
CARGO ?= cargo

.PHONY: setup build test test-fast reproduce results report-results lint fmt clean bench bench-python

setup:
	@bash scripts/setup.sh

build: setup
	$(CARGO) build --workspace --bins

# Then every benchmark once at its smallest size (BENCH_SMOKE=1: proves it still runs, measures
# nothing). The Slurm engine's test runs last, after the cargo tests (which build the stage
# binaries it uses): a private single-node cluster, the smoke profile on both engines
# (scripts/test-slurm.sh; SKIPPED with its reason where Slurm cannot run).
test: setup
	$(CARGO) test --workspace
	BENCH_SMOKE=1 $(CARGO) test --workspace --bench '*'
	@bash scripts/test-slurm.sh

# For development: every test but the learning tests (their names hold `learn`), the tests
# that signal or kill whole training runs (the stage binaries' signal sweep, kill -9, SIGTERM /
# SIGINT and the second signal: 40 s, 26 s, 40 s and 13 s on 2 cores), benches and Slurm.
# `make test` stays the full suite and the README's (and CI's) test command.
test-fast: setup
	$(CARGO) test --workspace -- --skip learn --skip never_die_by_signal --skip kill_9 --skip sigterm_or_sigint --skip second_signal

reproduce: build
	@ENGINE=$(ENGINE) bash scripts/reproduce.sh $(PROFILE)

# The committed results (README, "Results kept in the repository"): copy the small tables of
# the runs under RUNS into results/paper, and render results/paper and results/quick as
# report/paper/index.md and report/results-quick/index.md (report/quick is make reproduce's own).
RUNS ?= runs/paper
results:
	@bash scripts/keep-results.sh $(RUNS) results/paper

report-results: build
	rm -rf report/paper report/results-quick  # generated only: no figure of a renamed run stays behind
	"$${CARGO_TARGET_DIR:-target}/debug/report" --runs results/paper --out report/paper --readme README.md
	"$${CARGO_TARGET_DIR:-target}/debug/report" --runs results/quick --out report/results-quick --readme README.md

# Benchmarks (see BENCHMARKS.md), built with the optimised dev profile (`cargo bench` would
# build a second, release profile). bench-python installs a full torch (2.7 GB) in .venv-bench:
# the lean libtorch of .venv cannot be imported from Python.
bench: setup
	$(CARGO) test --bench ddpg_update -- 2

bench-python:
	@test -x .venv-bench/bin/python || (python3 -m venv .venv-bench && .venv-bench/bin/pip install -q torch==2.11.0)
	.venv-bench/bin/python bench/ddpg_update.py 2

lint: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps

fmt:
	$(CARGO) fmt --all

clean:
	$(CARGO) clean
