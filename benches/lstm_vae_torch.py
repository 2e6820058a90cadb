"""The LSTM-VAE of detector/src/lstm_vae/model.rs in PyTorch, for the speed comparison
in detector/benches/lstm_vae.rs: training throughput (sequences/s, one epoch over
random sequences), batched scoring (sequences/s, no gradients) and streaming latency (us/step, batch 1, LSTM state carried).
Prints one line of key=value pairs."""

import argparse
import math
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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--channels", type=int, default=17)
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--latent", type=int, default=3)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--sequences", type=int, default=1000)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)

    data = (0.5 + torch.cumsum(torch.empty(a.sequences, a.steps, a.channels).uniform_(-0.02, 0.02), 1)).clamp(0, 1)
    prior = torch.zeros(1, a.steps, a.latent)
    prior[0, :, -1] = torch.linspace(-1, 1, a.steps)
    model = LstmVae(a.channels, a.hidden, a.latent)
    optim = torch.optim.Adam(model.parameters(), lr=1e-3)

    def train_batch(i):
        x = data[i : i + a.batch]
        noisy = x + 0.05 * torch.randn_like(x)
        out = model(noisy, torch.randn(x.shape[0], a.steps, a.latent))
        l = loss(x, *out, prior)
        optim.zero_grad()
        l.backward()
        optim.step()

    for i in range(0, 3 * a.batch, a.batch):  # warm-up
        train_batch(i)
    started = time.perf_counter()
    for i in range(0, a.sequences, a.batch):
        train_batch(i)
    train_seq_per_s = a.sequences / (time.perf_counter() - started)

    # Batched scoring: the per-step NLL of whole sequences with z at its mean.
    with torch.no_grad():
        x = data[: a.batch]
        zeros = torch.zeros(x.shape[0], a.steps, a.latent)

        def score_batch():
            _, _, x_mean, x_var = model(x, zeros)
            return (0.5 * ((x - x_mean) ** 2 / x_var + x_var.log() + LN_2PI)).sum(-1)

        for _ in range(3):
            score_batch()
        rounds = 30
        started = time.perf_counter()
        for _ in range(rounds):
            score_batch()
        score_seq_per_s = rounds * a.batch / (time.perf_counter() - started)

    enc = nn.LSTMCell(a.channels, a.hidden)
    dec = nn.LSTMCell(a.latent, a.hidden)
    enc.load_state_dict({k[:-3]: v for k, v in model.encoder.state_dict().items()})
    dec.load_state_dict({k[:-3]: v for k, v in model.decoder.state_dict().items()})
    steps = 2000
    with torch.no_grad():
        he = ce = torch.zeros(1, a.hidden)
        hd = cd = torch.zeros(1, a.hidden)
        rows = data[0].repeat(steps // a.steps + 1, 1)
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
