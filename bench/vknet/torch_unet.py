#!/usr/bin/python3
"""PyTorch CPU baseline for bench_vknet: the DeepLSD UNet (facts 1) forward, eval, 2 threads.
Usage: torch_unet.py full|tiny WIDTH HEIGHT REPEATS   -> prints '<best seconds>'."""
import os
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'tools'))
from deeplsd_torch import DeepLSDNet  # noqa: E402  (the one network description)


def main():
    widths = [64, 128, 256, 512] if sys.argv[1] == 'full' else [32, 64, 128, 256]
    w, h, reps = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    torch.set_num_threads(2)
    torch.manual_seed(0)
    net = DeepLSDNet(widths).eval()
    x = torch.rand(1, 1, h, w)
    best = float('inf')
    with torch.no_grad():
        for _ in range(reps):
            t0 = time.perf_counter()
            net(x)
            best = min(best, time.perf_counter() - t0)
    print(best)


if __name__ == '__main__':
    main()
