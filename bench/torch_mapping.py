"""PyTorch reference timing for the reaction mapping (compare with `cargo bench --bench mapping`).

The same network as MAPPING.md (the paper's best architecture, state-dict names of the
reference), the same loss (CE + 2 * binary CE + 1 * L2 of the auxiliary head), Adam at
lr 0.001, batch 8, on the CPU. Prints samples/s of training steps and the latency of
one window's inference (eval mode, no_grad), for 1 and 2 threads.

Usage: python bench/torch_mapping.py [--steps N]
"""

import argparse
import json
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

FRAMES = 13  # k = 0, l = 12
FAU, HEAD, ANNOTATIONS = 35, 54, 10


class ReactionNet(nn.Module):
    def __init__(self, widths=(128, 128, 64, 8), dropout=0.6314):
        super().__init__()
        self.facs_input = nn.Linear(FRAMES * FAU, 64)
        self.pose_input = nn.Linear(FRAMES * HEAD, 32)
        layers, inputs = [], 96
        for width in widths:
            layers += [nn.Linear(inputs, width), nn.BatchNorm1d(width), nn.LeakyReLU(0.01), nn.Dropout(dropout)]
            inputs = width
        self.hidden = nn.ModuleList(layers)
        self.out = nn.Linear(inputs, 3)
        self.fc_rec = nn.Linear(widths[0], FRAMES * ANNOTATIONS)

    def forward(self, x):
        fau = torch.clamp(x[:, :, :FAU], 0, 1) - 0.5
        head = x[:, :, FAU:]
        h = torch.cat([self.facs_input(fau.flatten(1)), self.pose_input(head.flatten(1))], 1)
        aux = None
        for i, layer in enumerate(self.hidden):
            h = layer(h)
            if i == 1:
                aux = self.fc_rec(h)
        return self.out(h), aux


def loss_fn(logits, aux, y, a, lambda1=2.0, lambda2=1.0):
    ce = F.cross_entropy(logits, y)
    z_bin = torch.stack([torch.logsumexp(logits[:, :2], 1), logits[:, 2]], 1)
    binary = F.cross_entropy(z_bin, (y == 2).long())
    l2 = (a - aux).norm(dim=1).mean()
    return ce + lambda1 * binary + lambda2 * l2


def time_training(steps):
    torch.manual_seed(1)
    net = ReactionNet()
    net.train()
    opt = torch.optim.Adam(net.parameters(), lr=0.001)
    x = torch.rand(8, FRAMES, FAU + HEAD)
    y = torch.tensor([0, 1, 2, 0, 1, 2, 0, 1])
    a = (torch.rand(8, FRAMES * ANNOTATIONS) < 0.2).float()

    def step():
        opt.zero_grad()
        logits, aux = net(x)
        loss = loss_fn(logits, aux, y, a)
        loss.backward()
        opt.step()
        return loss.item()

    for _ in range(200):
        step()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    elapsed = time.perf_counter() - start
    return 8 * steps / elapsed


def time_inference(calls):
    torch.manual_seed(1)
    net = ReactionNet().eval()
    x = torch.rand(1, FRAMES, FAU + HEAD)
    with torch.no_grad():
        for _ in range(500):
            F.softmax(net(x)[0], 1)
        start = time.perf_counter()
        for _ in range(calls):
            F.softmax(net(x)[0], 1)
        elapsed = time.perf_counter() - start
    return elapsed / calls * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    results = {"torch": torch.__version__}
    for threads in (1, 2):
        torch.set_num_threads(threads)
        results[f"train_samples_per_s_threads{threads}"] = round(time_training(args.steps), 1)
        results[f"infer_single_window_us_threads{threads}"] = round(time_inference(5 * args.steps), 2)
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
