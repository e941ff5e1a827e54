#!/usr/bin/python3
"""PyTorch fixtures for the net module (tests/fixtures/net/).

Re-implements DeepLSD's VGGUNet + DF/AF heads with the reference module and key names
(../shared/docs/deeplsd-facts.md sections 1 and 2, so state_dict keys match the official
checkpoints), fills them with the seeded weights of dlsd::net::random_weights (reproduced bit for
bit here: splitmix64, docs/net.md "Random weights"), runs them on small odd-sized inputs and
writes:

  manifest.json                 the cases (widths, seed, init kind, sizes, files, max |fp32 - fp64|)
  <case>_input.f32              H x W float32 little-endian, uint8 / 255
  <case>_df.f32, <case>_af.f32  PyTorch outputs (computed in float64, stored as float32)
  <case>_<layer>.f32            per-block outputs (micro case only; NCHW, n = 1)
  micro_fp16.dlsd               the micro weights written by this script in the .dlsd format (fp16)
  ckpt_micro.tar                torch.save checkpoint {'model', 'optimizer', 'lr_scheduler', 'conf',
                                'epoch', 'losses', 'eval'} of the micro weights (fp32)
  ckpt_module_prefix.tar        a DataParallel-style checkpoint ('module.' prefix), widths [2,2,2,2]
  ckpt_legacy_fp16.pt           torch's pre-1.6 stream format, a bare fp16 state_dict, widths [1,1,1,1]

Weights are never committed for the tiny and full widths: the C++ tests regenerate them from the
seed. Run:  /usr/bin/python3 tools/make_net_fixtures.py [out_dir]   (torch 1.13, numpy)
       /usr/bin/python3 tools/make_net_fixtures.py --full-checkpoint out.tar   (full width, 34 MB)
"""
import json
import math
import os
import struct
import sys
import zlib
from collections import OrderedDict

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from deeplsd_torch import DeepLSDNet, architecture  # noqa: E402  (the one network description)


# ----------------------------------------------------------------------------- seeded weights
def expected_tensors(widths, with_nbt=False):
    blocks = architecture(widths)
    out = []

    def bn(p, c):
        for s in ('weight', 'bias', 'running_mean', 'running_var'):
            out.append((f'{p}.{s}', (c,)))
        if with_nbt:
            out.append((f'{p}.num_batches_tracked', ()))

    for p, cin, cmid, cout, is_head in blocks:
        out += [(f'{p}.0.weight', (cmid, cin, 3, 3)), (f'{p}.0.bias', (cmid,))]
        bn(f'{p}.2', cmid)
        out += [(f'{p}.3.weight', (cout, cmid, 3, 3)), (f'{p}.3.bias', (cout,))]
        bn(f'{p}.5', cout)
        if is_head:
            out += [(f'{p}.6.weight', (1, cout, 1, 1)), (f'{p}.6.bias', (1,))]
    return out


def splitmix64_uniform(seed, k0, n):
    """u_k for k = k0 .. k0 + n - 1 (docs/net.md): top 24 bits of splitmix64 output k / 2^24."""
    with np.errstate(over='ignore'):
        k = np.arange(k0, k0 + n, dtype=np.uint64)
        z = np.uint64(seed) + k * np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(40)).astype(np.float64) * 2.0**-24


def is_conv(name):
    return any(p in name for p in ('.0.', '.3.', '.6.'))


def init_range(name, fan_in, kind):
    pt = kind == 'pytorch'
    if not pt and name.endswith('.6.bias'):
        return 0.5, 1.5  # heads' 1x1 bias: keeps df_norm mostly > 0, so DF is not saturated at r
    if is_conv(name):
        b = 1.0 / math.sqrt(fan_in) if pt else (math.sqrt(6.0 / fan_in) if name.endswith('.weight') else 0.1)
        return -b, b
    if name.endswith('.weight'):
        return (1.0, 1.0) if pt else (0.5, 1.5)
    if name.endswith('.bias'):
        return (0.0, 0.0) if pt else (-0.5, 0.5)
    if name.endswith('.running_mean'):
        return (0.0, 0.0) if pt else (0.0, 0.5)
    return (1.0, 1.0) if pt else (0.5, 2.0)


def random_weights(widths, seed, kind='fixture'):
    """OrderedDict name -> float32 array, identical to dlsd::net::random_weights."""
    out = OrderedDict()
    k = 1
    fan_in = 1.0
    for name, shape in expected_tensors(widths):
        if len(shape) == 4:
            fan_in = float(shape[1] * shape[2] * shape[3])
        lo, hi = init_range(name, fan_in, kind)
        n = int(np.prod(shape)) if shape else 1
        u = splitmix64_uniform(seed, k, n)
        k += n
        out[name] = (lo + (hi - lo) * u).astype(np.float32).reshape(shape)
    return out


def build_model(widths, weights, nbt=0):
    m = DeepLSDNet(widths)
    sd = m.state_dict()
    assert [k for k in sd if not k.endswith('num_batches_tracked')] == list(weights), 'key order differs'
    for k in sd:
        sd[k] = torch.tensor(nbt, dtype=torch.int64) if k.endswith('num_batches_tracked') else \
            torch.from_numpy(weights[k].copy())
    m.load_state_dict(sd)
    return m.eval()


# ----------------------------------------------------------------------------- .dlsd writer
def write_dlsd(path, widths, r, weights, dtype):
    """The .dlsd format of docs/net.md (version 1); dtype 'f32' or 'f16'."""
    code, esize, npdt = (1, 4, '<f4') if dtype == 'f32' else (2, 2, '<f2')
    table = bytearray()
    off = 0
    for name, a in weights.items():
        table += struct.pack('<H', len(name)) + name.encode() + struct.pack('<B', a.ndim)
        table += b''.join(struct.pack('<q', d) for d in a.shape) + struct.pack('<Q', off)
        off += (a.size * esize + 63) // 64 * 64
    data_offset = (64 + len(table) + 63) // 64 * 64
    file_size = data_offset + off + 4
    head = b'DLSDNET\0' + struct.pack('<II4ifIQQ', 1, code, *widths, r, len(weights), file_size, data_offset)
    buf = bytearray(head.ljust(64, b'\0')) + table
    buf += b'\0' * (data_offset - len(buf))
    for a in weights.values():
        raw = a.astype(npdt).tobytes()
        buf += raw + b'\0' * ((-len(raw)) % 64)
    buf += struct.pack('<I', zlib.crc32(bytes(buf)))
    assert len(buf) == file_size
    with open(path, 'wb') as f:
        f.write(buf)


# ----------------------------------------------------------------------------- inputs and cases
def test_image(h, w, seed):
    """A uint8 / 255 image with lines, a blob and noise (so DF/AF vary)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = 0.3 + 0.4 * ((xx * 0.8 + yy * 0.5) % 11 < 5) + 0.2 * np.exp(-((xx - w / 3)**2 + (yy - h / 2)**2) / 30)
    img += rng.normal(0, 0.05, (h, w))
    return (np.clip(np.round(img * 255), 0, 255) / 255).astype(np.float32)


def save_f32(path, a):
    np.ascontiguousarray(a, dtype='<f4').tofile(path)


def run_case(out_dir, name, widths, seed, h, w, trace_layers=False):
    weights = random_weights(widths, seed, 'fixture')
    img = test_image(h, w, seed)
    x = torch.from_numpy(img)[None, None]
    m64 = build_model(widths, weights).double()
    trace = OrderedDict() if trace_layers else None
    with torch.no_grad():
        df, af = m64(x.double(), trace)
        df32, af32 = build_model(widths, weights)(x)
    files = {'input': f'{name}_input.f32', 'df': f'{name}_df.f32', 'af': f'{name}_af.f32'}
    save_f32(os.path.join(out_dir, files['input']), img)
    save_f32(os.path.join(out_dir, files['df']), df[0, 0].numpy())
    save_f32(os.path.join(out_dir, files['af']), af[0, 0].numpy())
    case = {'name': name, 'widths': list(widths), 'r': 5.0, 'seed': seed, 'init': 'fixture', 'height': h,
            'width': w, 'files': files,
            'torch_fp32_vs_fp64_max_abs': {'df': float((df32.double() - df).abs().max()),
                                           'af': float((af32.double() - af).abs().max())},
            'stats': {'df_min': float(df.min()), 'df_max': float(df.max()), 'df_mean': float(df.mean()),
                      'af_min': float(af.min()), 'af_max': float(af.max()), 'af_std': float(af.std())}}
    if trace is not None:
        case['trace'] = {}
        for lname, t in trace.items():
            fn = f'{name}_{lname}.f32'
            save_f32(os.path.join(out_dir, fn), t[0].numpy())
            case['trace'][lname] = {'file': fn, 'shape': list(t.shape)}
    print(f'{name}: widths {widths} {w}x{h}: DF [{case["stats"]["df_min"]:.3f}, {case["stats"]["df_max"]:.3f}]'
          f' mean {case["stats"]["df_mean"]:.3f}, AF [{case["stats"]["af_min"]:.3f}, {case["stats"]["af_max"]:.3f}]'
          f' std {case["stats"]["af_std"]:.3f}; torch fp32 vs fp64 {case["torch_fp32_vs_fp64_max_abs"]}')
    return case


def write_checkpoint(path, widths, seed, prefix='', legacy=False):
    """torch.save of a training-style checkpoint (facts 2): the state_dict under 'model' plus the
    other keys train.py writes, with tensors outside 'model' too (optimizer state)."""
    weights = random_weights(widths, seed, 'fixture')
    model = build_model(widths, weights, nbt=1234)
    sd = OrderedDict((prefix + k, v) for k, v in model.state_dict().items())
    if prefix:  # keep the _metadata attribute that state_dict() attaches, under the prefixed names
        sd._metadata = OrderedDict((prefix + k, v) for k, v in model.state_dict()._metadata.items())
    first = next(iter(model.parameters()))
    ckpt = {
        'model': sd,
        'optimizer': {'state': {0: {'step': torch.tensor(10.0), 'exp_avg': torch.zeros_like(first[:1]),
                                    'exp_avg_sq': torch.full((2, 3), 0.5, dtype=torch.float64)}},
                      'param_groups': [{'lr': 1e-3, 'betas': (0.9, 0.999), 'eps': 1e-8, 'weight_decay': 0,
                                        'amsgrad': False, 'maximize': False, 'foreach': None,
                                        'capturable': False, 'params': list(range(5))}]},
        'lr_scheduler': {'factor': 0.1, 'best': float('inf'), 'mode': 'min', 'patience': 10,
                         'cooldown_counter': 0, 'last_epoch': 3, '_last_lr': [1e-3]},
        'conf': {'data': {'name': 'wireframe_ha', 'resize': [333, 333], 'photometric_augmentation':
                          {'enable': True, 'primitives': ['random_brightness', 'motion_blur']}},
                 'model': {'name': 'deeplsd', 'tiny': False, 'sharpen': True, 'line_neighborhood': 5,
                           'loss_weights': {'df': 1.0, 'angle': 1.0}},
                 'train': {'seed': 0, 'epochs': 300, 'lr': 0.001, 'big_int': 2**40, 'neg': -7,
                           'unicode': 'caf\u00e9', 'none': None, 'bytes': b'\x00\x01'}},
        'epoch': 3,
        'losses': {'total': 0.75, 'df': 0.5, 'angle': 0.25, 'history': [1.0, 0.9, 0.8]},
        'eval': {'loss/total': 0.7},
    }
    if legacy:  # torch < 1.6 stream format; bare state_dict with fp16 storages to cover that path
        torch.save(OrderedDict((k, v.half() if v.is_floating_point() else v) for k, v in sd.items()), path,
                   _use_new_zipfile_serialization=False)
    else:
        torch.save(ckpt, path)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == '--full-checkpoint':
        # Test-only slow path (tests/net, label slow): a full-width official-style checkpoint
        # (34 MB, never committed) with seed 13, converted by the C++ test and compared with
        # random_weights(full, 13, Fixture).
        write_checkpoint(sys.argv[2], (64, 128, 256, 512), 13)
        return
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), '..', 'tests',
                                                                   'fixtures', 'net')
    os.makedirs(out_dir, exist_ok=True)
    torch.set_num_threads(2)
    micro, tiny, full = (4, 8, 16, 32), (32, 64, 128, 256), (64, 128, 256, 512)
    cases = [
        run_case(out_dir, 'micro_33x41', micro, 14, 41, 33, trace_layers=True),
        run_case(out_dir, 'micro_9x8', micro, 15, 8, 9),
        run_case(out_dir, 'tiny_37x29', tiny, 11, 29, 37),
        run_case(out_dir, 'tiny_64x48', tiny, 19, 48, 64),
        run_case(out_dir, 'full_35x27', full, 13, 27, 35),
    ]
    mw = random_weights(micro, 14, 'fixture')
    write_dlsd(os.path.join(out_dir, 'micro_fp16.dlsd'), micro, 5.0, mw, 'f16')
    write_checkpoint(os.path.join(out_dir, 'ckpt_micro.tar'), micro, 14)
    write_checkpoint(os.path.join(out_dir, 'ckpt_module_prefix.tar'), (2, 2, 2, 2), 16, prefix='module.')
    write_checkpoint(os.path.join(out_dir, 'ckpt_legacy_fp16.pt'), (1, 1, 1, 1), 17, legacy=True)
    # Spot values of the seeded generator, so the C++ test pins the two implementations together.
    tw = random_weights(tiny, 11, 'fixture')
    spots = {n: [float(tw[n].reshape(-1)[i]) for i in (0, tw[n].size - 1)]
             for n in ('backbone.block1.0.weight', 'backbone.deblock3.2.running_var', 'angle_head.6.bias')}
    pw = random_weights(tiny, 11, 'pytorch')
    spots['pytorch:backbone.block2.3.weight'] = [float(pw['backbone.block2.3.weight'].reshape(-1)[i])
                                                 for i in (0, 7)]
    manifest = {'generator': 'tools/make_net_fixtures.py', 'torch': torch.__version__, 'cases': cases,
                'micro_fp16': {'file': 'micro_fp16.dlsd', 'widths': list(micro), 'seed': 14, 'init': 'fixture'},
                'checkpoints': [{'file': 'ckpt_micro.tar', 'widths': list(micro), 'seed': 14, 'prefix': ''},
                                {'file': 'ckpt_module_prefix.tar', 'widths': [2, 2, 2, 2], 'seed': 16,
                                 'prefix': 'module.'}],
                'legacy_checkpoint': {'file': 'ckpt_legacy_fp16.pt', 'widths': [1, 1, 1, 1], 'seed': 17,
                                      'format': 'torch legacy (_use_new_zipfile_serialization=False), '
                                                'bare state_dict, fp16 storages'},
                'spot_values_tiny_seed11': spots}
    with open(os.path.join(out_dir, 'manifest.json'), 'w') as f:
        json.dump(manifest, f, indent=1)


if __name__ == '__main__':
    main()
