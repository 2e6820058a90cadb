"""The LSTM-VAE of detector/src/lstm_vae/model.rs in PyTorch, for the speed comparison
in detector/benches/lstm_vae.rs: training throughput (sequences/s, one epoch over
random sequences), batched scoring (sequences/s, no gradients) and streaming latency (us/step, batch 1, LSTM state carried).
Prints one line of key=value pairs.

With --serve it instead answers commands on stdin, one per line, so that the benchmark
can alternate its rounds with burn's in one run: `train STEPS HIDDEN THREADS BATCHES` or
`score STEPS HIDDEN THREADS BATCHES` times that many batches (after one untimed batch
the first time a shape is used) and prints `seq_per_s=X`."""

import argparse
import math
import sys
import time

import torch
from torch import nn
from torch.nn import functional as F

LN_2PI = math.log(2 * math.pi)


class LstmVae(nn.Module):
    def __init__(self, channels, hidden, latent, min_variance=1e-3):
        super().__init__()
        self.encoder = nn.LSTM(channels, hidden, batch_first=True)
        self.z_mean = nn.Linear(hidden, latent)
        self.z_variance = nn.Linear(hidden, latent)
        self.decoder = nn.LSTM(latent, hidden, batch_first=True)
        self.x_mean = nn.Linear(hidden, channels)
        self.x_variance = nn.Linear(hidden, channels)
        self.min_variance = min_variance

    def forward(self, x, latent_noise):
        h, _ = self.encoder(x)
        z_mean = self.z_mean(h)
        z_var = F.softplus(self.z_variance(h)) + self.min_variance
        z = z_mean + z_var.sqrt() * latent_noise
        hd, _ = self.decoder(z)
        return z_mean, z_var, self.x_mean(hd), F.softplus(self.x_variance(hd)) + self.min_variance


def loss(x, z_mean, z_var, x_mean, x_var, prior):
    nll = 0.5 * ((x - x_mean) ** 2 / x_var + x_var.log() + LN_2PI)
    kl = 0.5 * (z_var + (z_mean - prior) ** 2 - z_var.log() - 1.0)
    return (nll.sum() + kl.sum()) / x.shape[0]


class Setup:
    """One shape's model, optimiser, data and prior, as `main` and `serve` use them."""

    def __init__(self, steps, hidden, channels=17, latent=3, batch=32, sequences=1000):
        torch.manual_seed(0)
        self.steps, self.latent, self.batch, self.sequences = steps, latent, batch, sequences
        self.data = (0.5 + torch.cumsum(torch.empty(sequences, steps, channels).uniform_(-0.02, 0.02), 1)).clamp(0, 1)
        self.prior = torch.zeros(1, steps, latent)
        self.prior[0, :, -1] = torch.linspace(-1, 1, steps)
        self.model = LstmVae(channels, hidden, latent)
        self.optim = torch.optim.Adam(self.model.parameters(), lr=1e-3)
        self.next = 0

    def train_batch(self):
        i = self.next % (self.sequences - self.batch + 1)
        self.next += self.batch
        x = self.data[i : i + self.batch]
        noisy = x + 0.05 * torch.randn_like(x)
        out = self.model(noisy, torch.randn(x.shape[0], self.steps, self.latent))
        l = loss(x, *out, self.prior)
        self.optim.zero_grad()
        l.backward()
        self.optim.step()

    def score_batch(self):
        """The per-step NLL of whole sequences with z at its mean."""
        with torch.no_grad():
            x = self.data[: self.batch]
            _, _, x_mean, x_var = self.model(x, torch.zeros(x.shape[0], self.steps, self.latent))
            return (0.5 * ((x - x_mean) ** 2 / x_var + x_var.log() + LN_2PI)).sum(-1)


def timed(call, batches, batch):
    """Sequences per second of `batches` calls of `call`."""
    started = time.perf_counter()
    for _ in range(batches):
        call()
    return batches * batch / (time.perf_counter() - started)


def serve():
    setups, warm = {}, set()
    for line in sys.stdin:
        what, steps, hidden, threads, batches = line.split()
        steps, hidden, threads, batches = int(steps), int(hidden), int(threads), int(batches)
        torch.set_num_threads(threads)
        s = setups.get((steps, hidden))
        if s is None:
            s = setups[(steps, hidden)] = Setup(steps, hidden)
        call = s.train_batch if what == "train" else s.score_batch
        if (what, steps, hidden) not in warm:
            call()
            warm.add((what, steps, hidden))
        print(f"seq_per_s={timed(call, batches, s.batch):.1f}", flush=True)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--channels", type=int, default=17)
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--latent", type=int, default=3)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--sequences", type=int, default=1000)
    p.add_argument("--serve", action="store_true")
    a = p.parse_args()
    if a.serve:
        return serve()
    torch.set_num_threads(a.threads)
    s = Setup(a.steps, a.hidden, a.channels, a.latent, a.batch, a.sequences)

    for _ in range(3):  # warm-up
        s.train_batch()
    s.next = 0
    train_seq_per_s = timed(s.train_batch, a.sequences // a.batch, a.batch)

    for _ in range(3):
        s.score_batch()
    score_seq_per_s = timed(s.score_batch, 30, a.batch)

    model = s.model
    enc = nn.LSTMCell(a.channels, a.hidden)
    dec = nn.LSTMCell(a.latent, a.hidden)
    enc.load_state_dict({k[:-3]: v for k, v in model.encoder.state_dict().items()})
    dec.load_state_dict({k[:-3]: v for k, v in model.decoder.state_dict().items()})
    steps = 2000
    with torch.no_grad():
        he = ce = torch.zeros(1, a.hidden)
        hd = cd = torch.zeros(1, a.hidden)
        rows = s.data[0].repeat(steps // a.steps + 1, 1)
        started = time.perf_counter()
        for t in range(steps):
            x = rows[t : t + 1]
            he, ce = enc(x, (he, ce))
            z = model.z_mean(he)
            hd, cd = dec(z, (hd, cd))
            mean = model.x_mean(hd)
            var = F.softplus(model.x_variance(hd)) + model.min_variance
            score = 0.5 * ((x - mean) ** 2 / var + var.log() + LN_2PI).sum()
            score.item()
        stream_us = (time.perf_counter() - started) / steps * 1e6

    print(
        f"pytorch {torch.__version__} threads={a.threads} T={a.steps} H={a.hidden} batch={a.batch} "
        f"train_seq_per_s={train_seq_per_s:.1f} score_seq_per_s={score_seq_per_s:.1f} stream_us_per_step={stream_us:.1f}"
    )


if __name__ == "__main__":
    main()
