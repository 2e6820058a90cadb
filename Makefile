# The two commands of the README. Both set up what is missing first.
#   make demo   generate the quick scenario's dataset and inspect it
#   make test   run the whole test suite
CARGO ?= cargo

.PHONY: demo test setup bench

setup:
	@./scripts/setup-mujoco.sh
	@./scripts/setup-rerun.sh

demo: setup
	$(CARGO) run --quiet -- generate --scenario scenarios/quick.toml --out out/quick --force
	$(CARGO) run --quiet -- inspect out/quick

test: setup
	$(CARGO) test --workspace

bench: setup
	$(CARGO) bench --bench generation
