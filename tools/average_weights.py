#!/usr/bin/env python3
"""Uniform average of .dlsd weight files of one network ("model soup", Wortsman et al., ICML 2022).

    tools/average_weights.py OUT IN1 IN2 [IN3 ...] [--overwrite]

Every tensor of OUT is the mean of the inputs' tensors (computed in float64, stored in the first
input's dtype, fp16 rounding to nearest even as numpy does), BatchNorm running statistics
included; the header (widths, r, training frame) is the first input's. The inputs must have the
same dtype, widths, training frame and tensor table (docs/net.md "Weight file format"). It is
meant for fine-tunes of one initial model, whose weights lie in one basin: the bundled model's
recipe averages two of them (README "The bundled model"). Needs only numpy.
"""
import argparse
import os
import struct
import sys
import zlib

import numpy as np

MAGIC = b"DLSDNET\0"
DTYPES = {1: np.float32, 2: np.float16}


class WeightsError(Exception):
    pass


def parse(path):
    """(file bytes, numpy dtype, header key, [(name, data offset, element count)])."""
    try:
        b = bytearray(open(path, "rb").read())
    except OSError as e:
        raise WeightsError(f"{path}: cannot read: {e.strerror}")
    if len(b) < 68 or b[:8] != MAGIC:
        raise WeightsError(f"{path}: not a .dlsd weight file (wrong magic)")
    version, dtype = struct.unpack_from("<II", b, 8)
    count, = struct.unpack_from("<I", b, 36)
    size, data_off = struct.unpack_from("<QQ", b, 40)
    frame, = struct.unpack_from("<I", b, 56)
    if version != 1 or dtype not in DTYPES:
        raise WeightsError(f"{path}: unsupported version {version} or dtype {dtype}")
    if size != len(b) or zlib.crc32(b[:-4]) != struct.unpack_from("<I", b, size - 4)[0]:
        raise WeightsError(f"{path}: truncated or corrupt (size or checksum)")
    p, tensors = 64, []
    for _ in range(count):
        n, = struct.unpack_from("<H", b, p)
        name = b[p + 2:p + 2 + n].decode("ascii")
        p += 2 + n
        rank = b[p]
        dims = struct.unpack_from("<%dq" % rank, b, p + 1)
        off, = struct.unpack_from("<Q", b, p + 1 + 8 * rank)
        p += 1 + 8 * rank + 8
        tensors.append((name, dims, data_off + off, int(np.prod(dims)) if rank else 1))
    key = (dtype, b[16:36], frame)  # dtype, widths and r, training frame
    return b, DTYPES[dtype], key, tensors


def average(paths):
    out, dt, key, tensors = parse(paths[0])
    others = [parse(p) for p in paths[1:]]
    for p, (_, _, k2, t2) in zip(paths[1:], others):
        if k2 != key or [(n, d) for n, d, _, _ in t2] != [(n, d) for n, d, _, _ in tensors]:
            raise WeightsError(f"{p}: another network than {paths[0]} (dtype, widths, frame or tensors differ)")
    for i, (name, _, off, k) in enumerate(tensors):
        acc = np.frombuffer(out, dt, k, off).astype(np.float64)
        for b, _, _, t2 in others:
            acc += np.frombuffer(b, dt, k, t2[i][2]).astype(np.float64)
        mean = (acc / len(paths)).astype(dt)
        out[off:off + mean.nbytes] = mean.tobytes()
    struct.pack_into("<I", out, len(out) - 4, zlib.crc32(out[:-4]))
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("output")
    ap.add_argument("inputs", nargs="+")
    ap.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    a = ap.parse_args(argv)
    if len(a.inputs) < 2:
        ap.error("give at least two input files")
    if os.path.exists(a.output) and not a.overwrite:
        print(f"average_weights: '{a.output}' exists; pass --overwrite to replace it", file=sys.stderr)
        return 1
    try:
        data = average(a.inputs)
    except WeightsError as e:
        print(f"average_weights: {e}", file=sys.stderr)
        return 2
    tmp = a.output + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, a.output)
    print(f"{a.output}: the mean of {len(a.inputs)} models")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
