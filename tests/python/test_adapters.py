# The LIMAP and glue-factory adapters against those projects' documented contracts
# (docs/python.md); neither project is installed here.
import numpy as np
import pytest

import deeplsd_vk
from deeplsd_vk.gluefactory import DeepLSD
from deeplsd_vk.limap import DeepLSDDetector


@pytest.fixture(scope="module")
def gray(building):
    return np.ascontiguousarray(building[:160, 100:340])


@pytest.fixture(scope="module")
def reference_lines(gray):
    return deeplsd_vk.Detector.reference(device="cpu").detect(gray).lines


class CameraView:  # the one method LIMAP's detectors call
    def __init__(self, img):
        self.img = img

    def read_image(self, set_gray=True):
        assert set_gray
        return self.img


def test_limap_detect(gray, reference_lines):
    det = DeepLSDDetector(device="cpu")
    assert det.get_module_name() == "deeplsd" and det.max_num_2d_segs == 3000
    segs = det.detect(CameraView(gray))
    assert segs.dtype == np.float32 and segs.shape == (len(reference_lines), 5)
    # DeepLSD's settings (the reference pipeline), DeepLSD's output frame (+0.5), length as score.
    np.testing.assert_allclose(segs[:, :4], reference_lines.reshape(-1, 4) + 0.5, atol=1e-5)
    np.testing.assert_allclose(segs[:, 4], np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]), rtol=1e-5)
    np.testing.assert_array_equal(det.detect(gray), segs)  # an array works as well
    centre = DeepLSDDetector(device="cpu", frame="center").detect(gray)
    np.testing.assert_allclose(centre[:, :4], reference_lines.reshape(-1, 4), atol=1e-6)


def test_limap_longest_k_and_segments_files(gray, tmp_path):
    det = DeepLSDDetector({"max_num_2d_segs": 7}, device="cpu")
    all_segs = det.detect(gray)
    top = det.take_longest_k(all_segs, 7)
    assert len(top) == 7 and np.all(np.diff(top[:, 4]) <= 1e-4)
    assert top[:, 4].min() >= np.sort(all_segs[:, 4])[-7] - 1e-4
    assert det.take_longest_k(all_segs, -1) is all_segs
    out = det.detect_all_images(str(tmp_path), {3: gray, 5: gray[:, ::-1]})
    text = (tmp_path / "segments" / "segments_3.txt").read_text().splitlines()
    assert text[0] == "7" and len(text) == 8 and all(len(r.split()) == 4 for r in text[1:])
    np.testing.assert_allclose(out[3], top[:, :4], atol=1e-4)
    assert out[5].shape == (7, 4)


def test_gluefactory_contract(gray, reference_lines):
    rgb = np.stack([gray, gray, gray]).astype(np.float32) / 255  # C x H x W in [0, 1]
    batch = np.stack([rgb, rgb[:, :, ::-1]])  # B = 2
    model = DeepLSD({"max_num_lines": 40, "force_num_lines": True}, device="cpu")
    out = model({"image": batch})
    lines, scores, valid = (np.asarray(out[k]) for k in ("lines", "line_scores", "valid_lines"))
    assert lines.shape == (2, 40, 2, 2) and scores.shape == (2, 40) and valid.shape == (2, 40)
    for b in range(2):
        n = int(valid[b].sum())
        assert 0 < n <= 40 and valid[b, :n].all() and not valid[b, n:].any()
        lengths = np.linalg.norm(lines[b, :n, 0] - lines[b, :n, 1], axis=1)
        assert lengths.min() >= 15  # min_length
        np.testing.assert_allclose(scores[b, :n], np.sqrt(lengths), rtol=1e-5)
        assert np.all(np.diff(scores[b, :n]) <= 0)  # best first
        assert not lines[b, n:].any() and not scores[b, n:].any()  # zero padding
    # The first image's lines are the reference detector's (+0.5 frame), longest 40 of >= 15 px.
    ref = reference_lines + 0.5
    ref_len = np.linalg.norm(ref[:, 0] - ref[:, 1], axis=1)
    expect = np.sort(np.sqrt(ref_len[ref_len >= 15]))[::-1][:40]
    np.testing.assert_allclose(scores[0, :len(expect)], expect, rtol=1e-5)


def test_gluefactory_unbatched_and_gray(gray):
    model = DeepLSD(device="cpu")
    assert model.conf == {"min_length": 15, "max_num_lines": None, "force_num_lines": False}
    one = model({"image": (gray[None, None] / 255.0).astype(np.float32)})
    assert np.asarray(one["lines"]).ndim == 4  # B = 1 is batched
    two = model({"image": np.stack([gray[None], gray[None]]).astype(np.float32) / 255})
    assert isinstance(two["lines"], list) and len(two["lines"]) == 2  # lists otherwise, as glue-factory
    with pytest.raises(ValueError):
        DeepLSD({"force_num_lines": True})
    with pytest.raises(ValueError):
        model({"image": np.zeros((1, 2, 32, 32), np.float32)})


def test_gluefactory_torch(gray):
    torch = pytest.importorskip("torch")  # optional: only where torch is installed
    model = DeepLSD({"max_num_lines": 10, "force_num_lines": True}, device="cpu")
    out = model({"image": torch.from_numpy(gray[None, None].astype(np.float32) / 255)})
    assert isinstance(out["lines"], torch.Tensor) and out["lines"].shape == (1, 10, 2, 2)
    assert out["valid_lines"].dtype == torch.bool
