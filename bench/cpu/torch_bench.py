#!/usr/bin/python3
"""PyTorch CPU baseline for bench_cpu: same network (facts 1), 2 threads, NCHW and channels_last.
Usage: torch_bench.py WIDTH_SET(full|tiny) SIZE BATCH MODE(fwd|train) REPEATS
Prints one line per memory format: '<format> <best wall seconds> <CPU seconds of that run>'."""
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
        return torch.relu(self.heads[0](d)), torch.sigmoid(self.heads[1](d)) * math.pi


def main():
    widths = [64, 128, 256, 512] if sys.argv[1] == 'full' else [32, 64, 128, 256]
    size, batch, mode, reps = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
    torch.set_num_threads(2)
    torch.manual_seed(0)
    for fmt_name, fmt in (('nchw', torch.contiguous_format), ('channels_last', torch.channels_last)):
        net = Net(widths).to(memory_format=fmt)
        x = torch.rand(batch, 1, size, size).to(memory_format=fmt)
        best, best_cpu = float('inf'), float('inf')
        for r in range(reps + 1):  # the first run warms up
            t0, c0 = time.perf_counter(), time.process_time()
            if mode == 'fwd':
                net.eval()
                with torch.no_grad():
                    net(x)
            else:
                net.train()
                a, b = net(x)
                (a.mean() + b.mean()).backward()
            if r > 0 and time.perf_counter() - t0 < best:
                best, best_cpu = time.perf_counter() - t0, time.process_time() - c0
        print(fmt_name, best, best_cpu, flush=True)


if __name__ == '__main__':
    main()
