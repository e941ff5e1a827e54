#!/usr/bin/python3
"""Makes tests/fixtures/cpu/train_step.bin: one DeepLSD training step in PyTorch (issue 5).

A small UNet with the exact layer structure of facts section 1 (VGGUNet + df/angle heads) but
narrow widths (encoder [4, 8, 8, 16], heads 8 wide inside) so the fixture stays small; batch 2 at
an odd 22 x 19 crop (pooling floors to 11x9, 5x4, 2x2; the upsampling scales are non-integer).
It records the eval-mode forward of the initial weights, then one train-mode step: outputs, loss
(facts 6.4), parameter gradients, and the weights and running statistics after one Adam step
(torch.optim.Adam defaults, lr 1e-3; facts 6.3).

File format (little endian): b"DLSDFIX1", u32 count, then per tensor: u32 name length, name
(utf-8), u32 ndim, ndim x i64 shape, float32 data.  Run:  /usr/bin/python3 tools/make_cpu_fixtures.py
"""
import math
import os
import struct
import sys

import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from deeplsd_torch import DeepLSDNet  # noqa: E402  (the one network description)

R = 5.0
WIDTHS = [4, 8, 8, 16]
HEAD = 8
N, H, W = 2, 22, 19


def loss_fn(df_norm, line_level, gt_df, gt_af, valid):
    # facts 6.4: per image, masked by valid * [gt_df < r], normalized by the mask sum.
    mask = valid * (gt_df < R).float()
    norm = mask.sum(dim=[1, 2])
    norm[norm == 0] = 1
    target = -torch.log(gt_df / R + 1e-6)
    l_df = (torch.abs(df_norm - target) * mask).sum(dim=[1, 2]) / norm
    d = line_level - gt_af
    l_ang = (torch.minimum(d ** 2, (math.pi - d.abs()) ** 2) * mask).sum(dim=[1, 2]) / norm
    return (l_df + l_ang).mean(), l_df.mean(), l_ang.mean()


def main():
    torch.manual_seed(0)
    torch.set_num_threads(1)
    net = DeepLSDNet(WIDTHS, R, head_width=HEAD)
    with torch.no_grad():  # non-trivial BN affine and running statistics
        for m in net.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.3, 0.3)
                m.running_mean.uniform_(0.0, 0.5)
                m.running_var.uniform_(0.5, 2.0)
    g = torch.Generator().manual_seed(1)
    images = torch.rand(N, 1, H, W, generator=g)
    gt_df = torch.rand(N, H, W, generator=g) * 8.0
    gt_df[0, 3, 4] = 0.0  # the 1e-6 term
    gt_af = torch.rand(N, H, W, generator=g) * math.pi
    valid = torch.ones(N, H, W)
    valid[1, :, :5] = 0.0  # outside a homography warp
    out = []

    def add(name, t):
        out.append((name, t.detach().to(torch.float32).contiguous().numpy()))

    add('cfg/widths', torch.tensor(WIDTHS, dtype=torch.float32))
    add('cfg/r', torch.tensor([R]))
    for k in ('images', 'gt_df', 'gt_af', 'valid'):
        add('in/' + k, locals()[k])
    sd = {k: v.clone() for k, v in net.state_dict().items() if not k.endswith('num_batches_tracked')}
    for k, v in sd.items():
        add('w0/' + k, v)
    net.eval()
    with torch.no_grad():
        dfn, ll = net.raw(images)
    add('eval/df', R * torch.exp(-dfn))
    add('eval/af', ll)
    net.train()
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    opt.zero_grad()
    dfn, ll = net.raw(images)
    total, l_df, l_ang = loss_fn(dfn, ll, gt_df, gt_af, valid)
    total.backward()
    add('train/df_norm', dfn)
    add('train/line_level', ll)
    add('train/loss', torch.stack([total, l_df, l_ang]))
    for k, p in net.named_parameters():
        add('grad/' + k, p.grad)
    opt.step()
    for k, v in net.state_dict().items():
        if not k.endswith('num_batches_tracked'):
            add('w1/' + k, v)

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests', 'fixtures', 'cpu',
                        'train_step.bin')
    with open(path, 'wb') as f:
        f.write(b'DLSDFIX1')
        f.write(struct.pack('<I', len(out)))
        for name, a in out:
            nb = name.encode()
            f.write(struct.pack('<I', len(nb)))
            f.write(nb)
            f.write(struct.pack('<I', a.ndim))
            f.write(struct.pack('<%dq' % a.ndim, *a.shape))
            f.write(a.astype('<f4').tobytes())
    print('wrote', path, os.path.getsize(path), 'bytes; loss', float(total), file=sys.stderr)


if __name__ == '__main__':
    main()
