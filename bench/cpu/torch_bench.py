#!/usr/bin/python3
"""PyTorch CPU baseline for bench_cpu: same network (facts 1), 2 threads, NCHW and channels_last.
Usage: torch_bench.py WIDTH_SET(full|tiny) SIZE BATCH MODE(fwd|train) REPEATS
Prints one line per memory format: '<format> <best wall seconds> <CPU seconds of that run>'."""
import os
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'tools'))
from deeplsd_torch import DeepLSDNet  # noqa: E402  (the one network description)


def main():
    widths = [64, 128, 256, 512] if sys.argv[1] == 'full' else [32, 64, 128, 256]
    size, batch, mode, reps = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
    torch.set_num_threads(2)
    torch.manual_seed(0)
    for fmt_name, fmt in (('nchw', torch.contiguous_format), ('channels_last', torch.channels_last)):
        net = DeepLSDNet(widths).to(memory_format=fmt)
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
                a, b = net.raw(x)  # df_norm and line_level, the training outputs
                (a.mean() + b.mean()).backward()
            if r > 0 and time.perf_counter() - t0 < best:
                best, best_cpu = time.perf_counter() - t0, time.process_time() - c0
        print(fmt_name, best, best_cpu, flush=True)


if __name__ == '__main__':
    main()
