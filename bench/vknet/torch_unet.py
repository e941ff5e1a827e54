#!/usr/bin/python3
"""PyTorch baseline for bench_vknet: the DeepLSD UNet (facts 1) forward, eval, fp32; on the CPU
with 2 threads, or on CUDA (synchronized timings, cuDNN autotuning off so runs are comparable).
Usage: torch_unet.py full|tiny WIDTH HEIGHT REPEATS [cpu|cuda|auto]
  -> prints '<best seconds> <device>' (auto: cuda when torch.cuda.is_available())."""
import os
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'tools'))
from deeplsd_torch import DeepLSDNet  # noqa: E402  (the one network description)


def main():
    widths = [64, 128, 256, 512] if sys.argv[1] == 'full' else [32, 64, 128, 256]
    w, h, reps = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    want = sys.argv[5] if len(sys.argv) > 5 else 'cpu'
    dev = 'cuda' if want == 'cuda' or (want == 'auto' and torch.cuda.is_available()) else 'cpu'
    torch.set_num_threads(2)
    torch.manual_seed(0)
    net = DeepLSDNet(widths).eval().to(dev)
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
