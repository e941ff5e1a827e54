# deeplsd_vk.refine equals `deeplsd refine` on the same fields; vanishing_points on a synthetic
# scene with a known vanishing point.
import subprocess

import numpy as np
import pytest

import deeplsd_vk
from conftest import write_pgm


def write_pfm(path, field):
    h, w = field.shape
    with open(path, "wb") as f:
        f.write(b"Pf\n%d %d\n-1.0\n" % (w, h))
        f.write(np.ascontiguousarray(field[::-1], dtype="<f4").tobytes())  # PFM rows run bottom-up


def test_refine_equals_cli(building, deeplsd_bin, tmp_path):
    img = np.ascontiguousarray(building[:160, 80:320])
    r = deeplsd_vk.Detector.reference(device="cpu").detect(img, fields=True)
    out, vp_index, vps = deeplsd_vk.refine(r.lines, img, r.df, r.af)
    assert out.shape == r.lines.shape and out.dtype == np.float32 and vp_index.shape == (len(out),)
    assert vps.shape[1] == 3 and np.all(vp_index < len(vps))
    assert np.abs(out - r.lines).max() > 1e-4  # it moved something
    write_pgm(tmp_path / "img.pgm", img)
    write_pfm(tmp_path / "df.pfm", r.df)
    write_pfm(tmp_path / "af.pfm", r.af)
    np.save(tmp_path / "lines.npy", r.lines)
    subprocess.run([str(deeplsd_bin), "refine", "--image", str(tmp_path / "img.pgm"), "--lines",
                    str(tmp_path / "lines.npy"), "--df", str(tmp_path / "df.pfm"), "--af", str(tmp_path / "af.pfm"),
                    "-o", str(tmp_path / "out.npy")], check=True, capture_output=True)
    np.testing.assert_array_equal(out, np.load(tmp_path / "out.npy"))
    # N x 4 and pytlsd's N x 5 are accepted too.
    np.testing.assert_array_equal(deeplsd_vk.refine(r.lines.reshape(-1, 4), img, r.df, r.af)[0], out)
    with pytest.raises(ValueError):
        deeplsd_vk.refine(r.lines, img[:100], r.df, r.af)
    with pytest.raises(ValueError):
        deeplsd_vk.refine(r.lines, img, r.df, r.af, preset="fast")


def test_vanishing_points_known_scene():
    rng = np.random.default_rng(0)
    vp = np.array([400.0, 300.0])
    segs = []
    for _ in range(30):  # segments on lines through vp
        p = rng.uniform([0, 0], [200, 200])
        d = (vp - p) / np.linalg.norm(vp - p)
        segs.append([*p, *(p + 40 * d)])
    for _ in range(30):  # near-vertical ones: a VP at infinity
        x, y = rng.uniform(0, 300, 2)
        segs.append([x, y, x + rng.normal(0, 0.01), y + 50])
    vps, assignment = deeplsd_vk.vanishing_points(np.array(segs))
    assert vps.shape[1] == 3 and assignment.shape == (60,)
    first = vps[assignment[0]]
    np.testing.assert_allclose(first[:2] / first[2], vp, atol=1.0)
    assert len(set(assignment[:30])) == 1 and len(set(assignment[30:])) == 1 and assignment[0] != assignment[30]
    with pytest.raises(ValueError):
        deeplsd_vk.vanishing_points(np.zeros((5, 3)))
