# tools/widen_weights.py (Net2WiderNet, tiny -> full width): the widened file is a valid
# full-width model for the C++ loader, its tensors are the copies and shares the tool promises,
# and the network computes the same fields (oracle: the bundled model on the bundled image).
import subprocess

import numpy as np

from conftest import SOURCE, load_tool

MODEL = SOURCE / "models" / "deeplsd.dlsd"
ww, run = load_tool("widen_weights")


def pfm(path):
    with open(path, "rb") as f:
        assert f.readline().strip() == b"Pf"
        w, h = map(int, f.readline().split())
        f.readline()
        return np.frombuffer(f.read(), "<f4").reshape(h, w)


def test_copies_and_shares(tmp_path):
    out = tmp_path / "wide.dlsd"
    r = run(MODEL, out, "--split-noise", "0.2", "--seed", "3")
    assert r.returncode == 0, r.stderr
    _, widths, _, _, old = ww.read(MODEL)
    _, new_widths, _, _, new = ww.read(out)
    assert list(new_widths) == [2 * w for w in widths] == [64, 128, 256, 512]
    old, new = dict(old), dict(new)
    tol = 2e-3  # fp16 rounding of the shares (relative to the weight)
    # block2's first conv: filters copied (out c and c + 64), inputs shared (in c and c + 32).
    w, v = old["backbone.block2.0.weight"], new["backbone.block2.0.weight"]
    assert v.shape == (128, 64, 3, 3)
    np.testing.assert_array_equal(v[:64], v[64:])
    np.testing.assert_allclose(v[:64, :32] + v[:64, 32:], w, rtol=tol, atol=1e-6)
    assert not np.allclose(v[:64, :32], v[:64, 32:])  # the split noise makes the copies differ
    # deblock3 reads [up(deblock4) (128), block3 (128)]: each part is widened on its own.
    w, v = old["backbone.deblock3.0.weight"], new["backbone.deblock3.0.weight"]
    assert v.shape == (256, 512, 3, 3)
    np.testing.assert_allclose(v[:128, :128] + v[:128, 128:256], w[:, :128], rtol=tol, atol=1e-6)
    np.testing.assert_allclose(v[:128, 256:384] + v[:128, 384:], w[:, 128:], rtol=tol, atol=1e-6)
    # BatchNorm statistics are copied; the heads keep 64 inner channels and read 64 inputs.
    np.testing.assert_array_equal(new["backbone.block3.2.running_var"][:128], old["backbone.block3.2.running_var"])
    np.testing.assert_array_equal(new["backbone.block3.2.running_var"][128:], old["backbone.block3.2.running_var"])
    assert new["df_head.0.weight"].shape == (64, 64, 3, 3)
    np.testing.assert_array_equal(new["df_head.3.weight"], old["df_head.3.weight"])


def test_the_network_computes_the_same_fields(tmp_path, deeplsd_bin):
    wide = tmp_path / "wide.dlsd"
    assert run(MODEL, wide).returncode == 0
    img = SOURCE / "assets" / "building.jpg"
    fields = {}
    for tag, m in (("tiny", MODEL), ("wide", wide)):
        df, af = tmp_path / f"{tag}_df.pfm", tmp_path / f"{tag}_af.pfm"
        r = subprocess.run([str(deeplsd_bin), "fields", str(img), "--weights", str(m), "--device", "cpu",
                            "--df", str(df), "--af", str(af)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr  # the C++ loader accepts the file as a full-width model
        fields[tag] = pfm(df), pfm(af)
    ddf = np.abs(fields["tiny"][0] - fields["wide"][0])
    daf = np.abs(fields["tiny"][1] - fields["wide"][1])
    daf = np.minimum(daf, np.pi - daf)
    # Measured on the bundled image: DF max 0.0007 px, AF 99th percentile 0.00015 rad (its max,
    # 0.027 rad, is where the angle is undetermined, far from any line).
    assert ddf.max() < 0.005
    assert np.percentile(daf, 99) < 0.001


def test_bad_inputs_name_the_file_and_outputs_are_kept(tmp_path):
    wide = tmp_path / "wide.dlsd"
    assert run(MODEL, wide).returncode == 0
    micro = SOURCE / "tests" / "fixtures" / "net" / "micro_fp16.dlsd"  # [4, 8, 16, 32] -> [8 .. 64]
    r = run(micro, tmp_path / "micro2.dlsd")
    assert r.returncode == 0 and "[8, 16, 32, 64]" in r.stdout, r.stderr
    bad = tmp_path / "bad.dlsd"
    bad.write_bytes(MODEL.read_bytes()[:1000])
    r = run(bad, tmp_path / "x.dlsd")
    assert r.returncode == 2 and "bad.dlsd" in r.stderr
    before = wide.read_bytes()
    r = run(MODEL, wide)
    assert r.returncode == 1 and "--overwrite" in r.stderr and wide.read_bytes() == before
