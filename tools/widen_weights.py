#!/usr/bin/env python3
"""Widen a tiny .dlsd model to twice its widths with the same function (Net2WiderNet).

    tools/widen_weights.py IN OUT [--split-noise 0.1] [--seed 0] [--overwrite]

Net2WiderNet (Chen, Goodfellow & Shlens, ICLR 2016), for the VGG-UNet of docs/net.md: every
backbone channel c of width C becomes the two channels c and c + C of width 2C, with copies of
its conv filter, bias and BatchNorm parameters and statistics (conv -> ReLU -> BN is per
channel, so both copies carry the same activation), and the next conv reads each copy with a
share of the original input weight: (1/2 + e) and (1/2 - e), e drawn uniformly in
[-split_noise / 2, split_noise / 2] for every weight, so the two shares sum to the original and
the output is unchanged while the copies start to differ in training (identical copies would
get identical gradients and stay a tiny network). The decoder's inputs are concatenations
[upsampled decoder tensor, encoder skip] (facts 1.2); each part is widened on its own. The
heads keep their inner width of 64 and only read the widened backbone output.

The use: the tiny model trained so far starts a full-width one ([32, 64, 128, 256] ->
[64, 128, 256, 512]), so the two can be trained on for the same wall time from the same
function (issue 23). The output keeps the input's dtype, r and training frame; fp16 rounding of
the shares moves the fields slightly (tests/python/test_widen_weights.py measures it).
Needs only numpy.
"""
import argparse
import os
import struct
import sys
import zlib

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from average_weights import MAGIC, WeightsError, parse  # noqa: E402


def tiled(c):
    """New -> old channel index for a tensor of c channels widened to 2c: [0..c-1, 0..c-1]."""
    return np.concatenate([np.arange(c), np.arange(c)])


def read(path):
    b, dt, key, table = parse(path)
    widths = struct.unpack_from("<4i", b, 16)
    r, = struct.unpack_from("<f", b, 32)
    frame, = struct.unpack_from("<I", b, 56)
    tensors = [(name, np.frombuffer(b, dt, k, off).reshape(dims).astype(np.float64))
               for name, dims, off, k in table]
    return dt, widths, r, frame, tensors


def input_parts(name, shapes):
    """The channel counts of the parts concatenated at a backbone conv's input (old widths)."""
    blk, idx = name.split(".")[1], name.split(".")[2]
    if idx == "3":  # second conv of a block: reads the first one's output
        return [shapes[name.replace(".3.", ".0.")][0]]
    if blk == "block1":
        return None  # the image: one channel, not widened
    if blk.startswith("block"):
        return [shapes["backbone.block%d.3.weight" % (int(blk[5:]) - 1)][0]]
    k = int(blk[7:])  # deblockK
    if k == 4:
        return [shapes["backbone.block4.3.weight"][0]]
    return [shapes["backbone.deblock%d.3.weight" % (k + 1)][0], shapes["backbone.block%d.3.weight" % k][0]]


def split_input(w, parts, rng, noise):
    """w (out, in, kh, kw) -> (out, 2 in, kh, kw): each input channel's weight shared by its two copies."""
    out, start = [], 0
    for c in parts:
        seg = w[:, start:start + c]
        e = rng.uniform(-noise / 2, noise / 2, seg.shape)
        out += [seg * (0.5 + e), seg * (0.5 - e)]
        start += c
    return np.concatenate(out, axis=1)


def widen(tensors, noise, seed):
    rng = np.random.default_rng(seed)
    shapes = {n: t.shape for n, t in tensors}
    out = []
    for name, t in tensors:
        if name.startswith("backbone."):
            if t.ndim == 4:  # conv weight: copy the filters, share the inputs
                parts = input_parts(name, shapes)
                if parts is not None:
                    t = split_input(t, parts, rng, noise)
                t = t[tiled(t.shape[0])]
            else:  # conv bias, BatchNorm weight / bias / running statistics
                t = t[tiled(t.shape[0])]
        elif name.endswith(".0.weight"):  # a head's first conv reads the backbone output
            t = split_input(t, [t.shape[1]], rng, noise)
        out.append((name, t))
    return out


def write(path, dt, widths, r, frame, tensors):
    """A .dlsd file (docs/net.md "Weight file format"), tensors in the given order."""
    table, data, off = bytearray(), bytearray(), 0
    for name, t in tensors:
        a = np.ascontiguousarray(t.astype(dt))
        if not np.isfinite(a).all():
            raise WeightsError(f"{name}: a value does not fit {np.dtype(dt).name}")
        nb = name.encode("ascii")
        table += struct.pack("<H", len(nb)) + nb + bytes([a.ndim]) + struct.pack("<%dq" % a.ndim, *a.shape)
        table += struct.pack("<Q", off)
        raw = a.tobytes()
        data += raw + bytes((-len(raw)) % 64)
        off += len(raw) + (-len(raw)) % 64
    data_off = 64 + len(table) + (-(64 + len(table))) % 64
    size = data_off + len(data) + 4
    dcode = {np.dtype(np.float32): 1, np.dtype(np.float16): 2}[np.dtype(dt)]
    head = MAGIC + struct.pack("<II4ifIQQII", 1, dcode, *widths, r, len(tensors), size, data_off, frame, 0)
    b = bytearray(head + table + bytes(data_off - 64 - len(table)) + data)
    b += struct.pack("<I", zlib.crc32(b))
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(b)
    os.replace(tmp, path)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--split-noise", type=float, default=0.1,
                    help="width of the uniform spread of the two copies' input shares (default 0.1)")
    ap.add_argument("--seed", type=int, default=0, help="seed of that spread (default 0)")
    ap.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    a = ap.parse_args(argv)
    if not 0 <= a.split_noise < 1:
        ap.error("--split-noise must be in [0, 1)")
    if os.path.exists(a.output) and not a.overwrite:
        print(f"widen_weights: '{a.output}' exists; pass --overwrite to replace it", file=sys.stderr)
        return 1
    try:
        dt, widths, r, frame, tensors = read(a.input)
        if widths[1:] != tuple(2 * w for w in widths[:-1]):
            raise WeightsError(f"{a.input}: widths {list(widths)} are not a VGG-UNet's doubling series")
        new = tuple(2 * w for w in widths)
        write(a.output, dt, new, r, frame, widen(tensors, a.split_noise, a.seed))
    except WeightsError as e:
        print(f"widen_weights: {e}", file=sys.stderr)
        return 2
    print(f"{a.output}: widths {list(widths)} -> {list(new)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
