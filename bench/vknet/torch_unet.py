#!/usr/bin/python3
"""PyTorch baseline for bench_vknet: the DeepLSD UNet (facts 1) forward, eval, fp32; on the CPU
with 2 threads, or on CUDA (synchronized timings, cuDNN autotuning off so runs are comparable).
Usage: torch_unet.py full|tiny WIDTH HEIGHT REPEATS [cpu|cuda|auto]
  -> prints '<best seconds> <device>' (auto: cuda when torch.cuda.is_available())."""
import math
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def block(cin, cmid, cout):
    return nn.Sequential(nn.Conv2d(cin, cmid, 3, padding=1), nn.ReLU(), nn.BatchNorm2d(cmid),
                         nn.Conv2d(cmid, cout, 3, padding=1), nn.ReLU(), nn.BatchNorm2d(cout))


class Net(nn.Module):
    def __init__(self, s):
        super().__init__()
        self.pool = nn.AvgPool2d(2, 2)
        self.enc = nn.ModuleList([block(1, s[0], s[0]), block(s[0], s[1], s[1]),
                                  block(s[1], s[2], s[2]), block(s[2], s[3], s[3])])
        self.dec = nn.ModuleList([block(s[3], s[2], s[2]), block(2 * s[2], s[2], s[1]),
                                  block(2 * s[1], s[1], s[0]), block(2 * s[0], s[0], s[0])])
        self.heads = nn.ModuleList([nn.Sequential(block(s[0], 64, 64), nn.Conv2d(64, 1, 1))
                                    for _ in range(2)])

    def forward(self, x):
        f = []
        for i, b in enumerate(self.enc):
            x = b(x if i == 0 else self.pool(x))
            f.append(x)
        d = self.dec[0](f[3])
        for j in range(1, 4):
            sk = f[3 - j]
            d = self.dec[j](torch.cat([F.interpolate(d, size=sk.shape[2:], mode='bilinear'), sk], 1))
        return 5 * torch.exp(-torch.relu(self.heads[0](d))), torch.sigmoid(self.heads[1](d)) * math.pi


def main():
    widths = [64, 128, 256, 512] if sys.argv[1] == 'full' else [32, 64, 128, 256]
    w, h, reps = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    want = sys.argv[5] if len(sys.argv) > 5 else 'cpu'
    dev = 'cuda' if want == 'cuda' or (want == 'auto' and torch.cuda.is_available()) else 'cpu'
    torch.set_num_threads(2)
    torch.manual_seed(0)
    net = Net(widths).eval().to(dev)
    x = torch.rand(1, 1, h, w, device=dev)
    sync = torch.cuda.synchronize if dev == 'cuda' else (lambda: None)
    best = float('inf')
    with torch.no_grad():
        if dev == 'cuda':
            net(x)  # warm-up: CUDA context, kernels
            sync()
        for _ in range(reps):
            t0 = time.perf_counter()
            net(x)
            sync()
            best = min(best, time.perf_counter() - t0)
    print(best, dev)


if __name__ == '__main__':
    main()
