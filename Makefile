# The two commands of the README. Both set up what is missing first.
#   make demo   generate the realistic quick scenario's dataset, train the LSTM-VAE on it, score it
#   make test   run the whole test suite
#
# Both build through `cargo test --workspace`, so they share one build: a plain
# `cargo build` resolves the dependencies' features without the dev-dependencies
# (criterion, tempfile) and would compile burn, arrow and Rerun a second time. The demo
# then runs the binary that build made.
CARGO ?= cargo
TARGET_DIR := $(or $(CARGO_TARGET_DIR),target)
FEEDLAB := $(TARGET_DIR)/debug/feedlab

.PHONY: demo test setup build install bench fuzz

# Where `make install` puts feedlab: $(PREFIX)/bin.
PREFIX ?= $(HOME)/.local

setup:
	@./scripts/setup-mujoco.sh
	@./scripts/setup-rerun.sh

build: setup
	@echo "make: building feedlab and its tests (the first build compiles Rerun, burn and arrow: tens of minutes on 2 cores)"
	$(CARGO) test --workspace --no-run

demo: build
	$(FEEDLAB) generate --scenario scenarios/quick-realistic.toml --out out/quick-realistic --force
	$(FEEDLAB) inspect out/quick-realistic --plot out/quick-realistic-signals.png
	$(FEEDLAB) train --data out/quick-realistic --pretrain out/quick-realistic --channels raw17 --out out/quick-realistic-model --force
	$(FEEDLAB) score --model out/quick-realistic-model --data out/quick-realistic --set test --out out/quick-realistic-scores.parquet --plot out/quick-realistic-scores.png
	@echo "next: every detector on these 10 people, leave-one-person-out, with intervals: $(FEEDLAB) experiment experiments/quick-realistic.toml --jobs 2"

# Puts the binary the demo and the tests use on PATH (no second build). It loads MuJoCo
# from this clone's .deps/, so keep the clone.
install: build
	install -d "$(PREFIX)/bin"
	install -m 755 "$(FEEDLAB)" "$(PREFIX)/bin/feedlab"
	@echo "installed $(PREFIX)/bin/feedlab; if \`feedlab --version\` is not found, add $(PREFIX)/bin to PATH"

# The house habits first (formatting, lints as errors), then every test.
test: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets --quiet -- -D warnings
	$(CARGO) test --workspace
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps --quiet

bench: setup
	@./scripts/setup-torch.sh
	$(CARGO) bench -p feedlab-sim --bench generation
	$(CARGO) bench -p feedlab-detector --bench lstm_vae

# Mutation fuzzing of every reader for about 10 minutes (13 targets x 45 s), printing the
# cases each ran; the test suite runs 300 cases per in-process target, 30 per process one.
fuzz: setup
	FEEDLAB_FUZZ_SECS=45 $(CARGO) test --workspace --test integration -- fuzz:: --nocapture --test-threads 1
