# The two commands of the README. Both set up what is missing first.
#   make demo   generate the quick scenario's dataset, train the LSTM-VAE on it, score it
#   make test   run the whole test suite
CARGO ?= cargo

.PHONY: demo test setup bench

setup:
	@./scripts/setup-mujoco.sh
	@./scripts/setup-rerun.sh

demo: setup
	$(CARGO) run --quiet -- generate --scenario scenarios/quick.toml --out out/quick --force
	$(CARGO) run --quiet -- inspect out/quick --plot out/quick-signals.png
	$(CARGO) run --quiet -- train --data out/quick --pretrain out/quick --channels raw17 --out out/quick-model --force
	$(CARGO) run --quiet -- score --model out/quick-model --data out/quick --set test --out out/quick-scores.parquet --plot out/quick-scores.png

test: setup
	$(CARGO) test --workspace

bench: setup
	@./scripts/setup-torch.sh
	$(CARGO) bench --bench generation
	$(CARGO) bench -p feedlab-detector --bench lstm_vae
