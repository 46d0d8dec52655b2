# The two commands a new machine needs: `make reproduce` and `make test`.
# Both run `setup` first, which installs what is missing and is quick when all is there.
PROFILE ?= quick
CARGO ?= cargo

.PHONY: setup build test reproduce lint fmt clean

setup:
	@bash scripts/setup.sh

build: setup
	$(CARGO) build --workspace --bins

test: setup
	$(CARGO) test --workspace

reproduce: build
	@bash scripts/reproduce.sh $(PROFILE)

lint: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

fmt:
	$(CARGO) fmt --all

clean:
	$(CARGO) clean
