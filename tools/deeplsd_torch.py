"""DeepLSD's VGG-UNet + DF/AF heads in PyTorch: the one Python description of the network, used by
tools/make_net_fixtures.py, tools/make_cpu_fixtures.py and the PyTorch baselines of bench/cpu and
bench/vknet. It mirrors net::architecture() (src/net/architecture.cpp): the same blocks, wiring and
state_dict keys as the official checkpoints (../shared/docs/deeplsd-facts.md sections 1 and 2).

Blocks, in state_dict order, for encoder widths s1..sD (D = depth, 4 for DeepLSD):
  backbone.block1..blockD   conv_block(1 or s_{k-1}, s_k, s_k), avgpool 2x2 between them
  backbone.deblockD         conv_block(sD, s_{D-1}, s_{D-1}) on blockD
  backbone.deblock{k<D}     conv_block(2 s_k, s_k, s_{k-1} (s1 for k = 1)) on
                            cat([bilinear_up(previous decoder block -> skip size), block k])
  df_head, angle_head       conv_block(s1, 64, 64) + conv1x1(64 -> 1) + ReLU (DF) / Sigmoid (AF)
Outputs (facts 1.4, sharpen): df_norm = the DF head's output (>= 0), DF = r exp(-df_norm),
line_level = AF = pi sigmoid(angle logits).
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

HEAD_WIDTH = 64


def architecture(widths, head_width=HEAD_WIDTH):
    """[(prefix, cin, cmid, cout, is_head)] in state_dict order (net::architecture)."""
    s, d = list(widths), len(widths)
    assert d >= 2
    out = [(f'backbone.block{k + 1}', s[k - 1] if k else 1, s[k], s[k], False) for k in range(d)]
    for k in range(d - 1, -1, -1):
        below = s[max(k - 1, 0)]
        cin, cmid = (s[k], below) if k == d - 1 else (2 * s[k], s[k])
        out.append((f'backbone.deblock{k + 1}', cin, cmid, below, False))
    out += [('df_head', s[0], head_width, head_width, True), ('angle_head', s[0], head_width, head_width, True)]
    return out


def conv_block(cin, cmid, cout):
    # conv -> ReLU -> BN -> conv -> ReLU -> BN (facts 1.2): indices 0..5
    return nn.Sequential(nn.Conv2d(cin, cmid, 3, padding=1), nn.ReLU(inplace=True), nn.BatchNorm2d(cmid),
                         nn.Conv2d(cmid, cout, 3, padding=1), nn.ReLU(inplace=True), nn.BatchNorm2d(cout))


class VGGUNet(nn.Module):
    def __init__(self, widths):
        super().__init__()
        self.depth = len(widths)
        self.pool = nn.AvgPool2d(2, 2)
        for prefix, cin, cmid, cout, is_head in architecture(widths):
            if not is_head:
                self.add_module(prefix.split('.')[1], conv_block(cin, cmid, cout))

    def forward(self, x, trace=None):
        def rec(name, t):
            if trace is not None:
                trace[name] = t
            return t

        enc = []
        for k in range(self.depth):
            x = rec(f'block{k + 1}', getattr(self, f'block{k + 1}')(self.pool(x) if k else x))
            enc.append(x)
        d = rec(f'deblock{self.depth}', getattr(self, f'deblock{self.depth}')(enc[-1]))
        for k in range(self.depth - 2, -1, -1):
            skip = enc[k]
            up = F.interpolate(d, size=skip.shape[2:], mode='bilinear', align_corners=False)
            d = rec(f'deblock{k + 1}', getattr(self, f'deblock{k + 1}')(torch.cat([up, skip], dim=1)))
        return d


def head(cin, width, act):
    return nn.Sequential(*conv_block(cin, width, width), nn.Conv2d(width, 1, 1), act)


class DeepLSDNet(nn.Module):
    """forward(x) -> (DF, AF), each [B, 1, H, W]; raw(x) -> (df_norm, line_level), each [B, H, W]."""

    def __init__(self, widths, r=5.0, head_width=HEAD_WIDTH):
        super().__init__()
        self.r = r
        self.backbone = VGGUNet(widths)
        self.df_head = head(widths[0], head_width, nn.ReLU())
        self.angle_head = head(widths[0], head_width, nn.Sigmoid())

    def heads(self, x, trace=None):
        feat = self.backbone(x, trace)
        df_norm = self.df_head(feat)
        logits = self.angle_head[:-1](feat)
        if trace is not None:
            trace['df_head'] = df_norm
            trace['angle_head'] = logits
        return df_norm, logits

    def forward(self, x, trace=None):
        df_norm, logits = self.heads(x, trace)
        return self.r * torch.exp(-df_norm), torch.sigmoid(logits) * math.pi

    def raw(self, x):
        df_norm, logits = self.heads(x)
        return df_norm.squeeze(1), torch.sigmoid(logits).squeeze(1) * math.pi
