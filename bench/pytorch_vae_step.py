#!/usr/bin/env python3
"""PyTorch CPU reference for one score-VAE training step (COTRATE, "Technical Approach").

Same architecture, losses and optimizer as cotrate-core's `vae::VaeTrainer::step`:
Conv1d(S->64,k=11)+ReLU, Conv1d(64->64,k=7)+ReLU, adaptive avg pool, Linear(64->16) heads for
mu/logvar, reparameterisation, decoder Conv1d(16->64,k=1)+ReLU, Conv1d(64->S,k=1) reconstructing
the last row; L = 16*KL + 16*REC + 3*VICReg(25,25,1) + (35/3)*INC; Adam. One step = batch of 128
anchor/positive pairs, both windows forward and backward (one forward of 256 windows), Adam.

Input is generated directly in PyTorch's native (batch, channel, time) layout, so the step
contains no transpose: the most favourable setting for PyTorch.

    python3 bench/pytorch_vae_step.py --profile spot|husky --threads 2 --json out.json
prints and writes {"median_ms", "min_ms", "runs"}.
"""
import argparse
import json
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

SHAPES = {"spot": (100, 129), "husky": (1000, 33)}


class ScoreVae(nn.Module):
    def __init__(self, s, latent=16, c1=64, c2=64, k1=11, k2=7):
        super().__init__()
        self.conv1 = nn.Conv1d(s, c1, k1)
        self.conv2 = nn.Conv1d(c1, c2, k2)
        self.fc_mu = nn.Linear(c2, latent)
        self.fc_lv = nn.Linear(c2, latent)
        self.dec1 = nn.Conv1d(latent, c2, 1)
        self.dec2 = nn.Conv1d(c2, s, 1)

    def forward(self, x):  # x: (B, S, W)
        h = F.relu(self.conv2(F.relu(self.conv1(x))))
        h = F.adaptive_avg_pool1d(h, 1).squeeze(-1)
        mu, lv = self.fc_mu(h), self.fc_lv(h)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * lv)
        y = self.dec2(F.relu(self.dec1(z.unsqueeze(-1)))).squeeze(-1)
        return mu, lv, y


def off_diagonal(m):
    n = m.shape[0]
    return m.flatten()[:-1].view(n - 1, n + 1)[:, 1:].flatten()


def vicreg(a, b, lam=25.0, mu=25.0, nu=1.0):
    n, d = a.shape
    inv = F.mse_loss(a, b)
    a = a - a.mean(0)
    b = b - b.mean(0)
    std_a = torch.sqrt(a.var(0) + 1e-4)
    std_b = torch.sqrt(b.var(0) + 1e-4)
    var = F.relu(1 - std_a).mean() / 2 + F.relu(1 - std_b).mean() / 2
    cov_a = a.T @ a / (n - 1)
    cov_b = b.T @ b / (n - 1)
    cov = off_diagonal(cov_a).pow(2).sum() / d + off_diagonal(cov_b).pow(2).sum() / d
    return lam * inv + mu * var + nu * cov


def step(model, opt, x, last_row, inc_target, inc_mask, n, alpha=16.0, beta=16.0, gamma=3.0):
    opt.zero_grad(set_to_none=True)
    mu, lv, y = model(x)
    kl = torch.mean(-0.5 * torch.sum(1 + lv - mu.pow(2) - lv.exp(), dim=1))
    rec = F.mse_loss(y, last_row)
    vic = vicreg(mu[:n], mu[n:])
    m = inc_mask.unsqueeze(-1)
    inc = ((mu[:n] - inc_target).pow(2) * m).sum() / (m.sum() * mu.shape[1]).clamp(min=1)
    loss = alpha * kl + beta * rec + gamma * vic + (alpha + beta + gamma) / 3 * inc
    loss.backward()
    opt.step()
    return loss.item()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", choices=sorted(SHAPES), default="spot")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--json")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    w, s = SHAPES[args.profile]
    n = args.batch
    model = ScoreVae(s)
    opt = torch.optim.Adam(model.parameters(), lr=1.6e-3, betas=(0.9, 0.999), eps=1e-8)
    x = torch.randn(2 * n, s, w)
    last_row = x[:, :, -1].contiguous()
    inc_target = torch.randn(n, 16) * 0.1
    inc_mask = (torch.arange(n) % 5 == 0).float()
    for _ in range(args.warmup):
        step(model, opt, x, last_row, inc_target, inc_mask, n)
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        step(model, opt, x, last_row, inc_target, inc_mask, n)
        times.append((time.perf_counter() - t0) * 1e3)
    out = {"median_ms": statistics.median(times), "min_ms": min(times), "runs": args.runs,
           "profile": args.profile, "threads": args.threads, "torch": torch.__version__}
    print(json.dumps(out))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f)


if __name__ == "__main__":
    main()
