# tools/average_weights.py (the weight average of the bundled model's recipe): arithmetic
# oracles on the bundled model and its negation, and clear errors for files that do not match.
import struct
import zlib

import numpy as np

from conftest import SOURCE, load_tool

MODEL = SOURCE / "models" / "deeplsd.dlsd"
aw, run = load_tool("average_weights")


def tensors(path):
    b, dt, _, table = aw.parse(path)
    return [np.frombuffer(b, dt, k, off).astype(np.float64) for _, _, off, k in table]


def negated(src, dst):
    """The model with every stored value negated (exact in fp16), with a valid checksum."""
    b, dt, _, table = aw.parse(src)
    for _, _, off, k in table:
        v = -np.frombuffer(b, dt, k, off)
        b[off:off + v.nbytes] = v.tobytes()
    struct.pack_into("<I", b, len(b) - 4, zlib.crc32(b[:-4]))
    dst.write_bytes(bytes(b))


def test_mean_of_one_model_twice_is_that_model(tmp_path):
    out = tmp_path / "same.dlsd"
    assert run(out, MODEL, MODEL).returncode == 0
    assert out.read_bytes() == MODEL.read_bytes()


def test_tensors_are_the_element_means(tmp_path):
    neg = tmp_path / "neg.dlsd"
    negated(MODEL, neg)
    zero, third = tmp_path / "zero.dlsd", tmp_path / "third.dlsd"
    assert run(zero, MODEL, neg).returncode == 0
    assert all(not t.any() for t in tensors(zero))  # (a + -a) / 2 = 0
    assert run(third, MODEL, MODEL, neg).returncode == 0  # (a + a - a) / 3 = a / 3, rounded to fp16
    for got, a in zip(tensors(third), tensors(MODEL)):
        np.testing.assert_array_equal(got, (a / 3).astype(np.float16).astype(np.float64))
    assert zero.read_bytes()[:64] == MODEL.read_bytes()[:64]  # the header is the first input's


def test_mismatched_or_broken_inputs_name_the_file(tmp_path):
    micro = SOURCE / "tests" / "fixtures" / "net" / "micro_fp16.dlsd"
    r = run(tmp_path / "x.dlsd", MODEL, micro)
    assert r.returncode == 2 and "micro_fp16.dlsd: another network" in r.stderr
    bad = tmp_path / "bad.dlsd"
    m = MODEL.read_bytes()
    bad.write_bytes(m[:-1] + bytes([m[-1] ^ 0xFF]))  # a wrong checksum
    r = run(tmp_path / "x.dlsd", MODEL, bad)
    assert r.returncode == 2 and "bad.dlsd: truncated or corrupt" in r.stderr
    assert not (tmp_path / "x.dlsd").exists()
    keep = tmp_path / "keep.dlsd"
    keep.write_bytes(b"mine")
    r = run(keep, MODEL, MODEL)
    assert r.returncode == 1 and "--overwrite" in r.stderr and keep.read_bytes() == b"mine"
