# deeplsd_vk.lsd (pytlsd drop-in) and lsd_classic (LSD 1.6) against the reference outputs.
import numpy as np
import pytest

import deeplsd_vk
from conftest import SHARED

REF = SHARED / "lsd-reference"


def reference(folder, name):
    path = REF / folder / f"{name}.txt"
    if not path.exists():
        pytest.skip(f"{path} absent (../shared/data)")
    return np.loadtxt(path, ndmin=2)


def test_lsd_is_pytlsd(building):
    ref = reference("pytlsd-classic", "building")  # x1 y1 x2 y2 width p -log10(NFA)
    out = deeplsd_vk.lsd(building)
    assert out.dtype == np.float32 and out.shape == (len(ref), 5)
    np.testing.assert_allclose(out[:, :4], ref[:, :4], atol=1e-4)
    np.testing.assert_allclose(out[:, 4], ref[:, 5], atol=1e-6)  # column 4 is p (pytlsd's quirk)
    # pytlsd converts any input to float: uint8 and float64 give the same segments.
    np.testing.assert_array_equal(deeplsd_vk.lsd(building.astype(np.float64)), out)


def test_lsd_classic_is_lsd16(building):
    ref = reference("ipol-1.6", "building")
    out = deeplsd_vk.lsd_classic(building)
    assert out.dtype == np.float32 and out.shape == (len(ref), 7)
    np.testing.assert_allclose(out[:, :4], ref[:, :4], atol=1e-4)
    np.testing.assert_allclose(out[:, 4:], ref[:, 4:], rtol=1e-5, atol=1e-4)


def read_pfm_gz(path):
    import gzip
    with gzip.open(path, "rb") as f:
        assert f.readline().strip() == b"Pf"
        w, h = map(int, f.readline().split())
        little = float(f.readline()) < 0
        data = np.frombuffer(f.read(), dtype="<f4" if little else ">f4", count=w * h)
    return data.reshape(h, w)[::-1].astype(np.float32)  # PFM rows run bottom-up


@pytest.mark.parametrize("grad_nfa", [False, True])
def test_lsd_external_gradient_is_pytlsd(building, grad_nfa):
    ref = reference("pytlsd-gradient", "building.gradnfa" if grad_nfa else "building")
    d = REF / "pytlsd-gradient"
    norm, angle = read_pfm_gz(d / "building.gradnorm.pfm.gz"), read_pfm_gz(d / "building.gradangle.pfm.gz")
    out = deeplsd_vk.lsd(building.astype(np.float64), scale=1.0, gradnorm=norm, gradangle=angle, grad_nfa=grad_nfa)
    # Gradient mode matches pytlsd closely but not bit for bit (tests/lsd/test_oracle.cpp, docs/lsd.md):
    # nearly every reference segment has an identical one (1e-3 px, same p) in ours.
    assert out.shape[1] == 5 and abs(len(out) - len(ref)) <= 0.01 * len(ref)
    d = np.abs(out[None, :, :4] - ref[:, None, :4]).max(axis=2)
    best = d.argmin(axis=1)
    same = (d[np.arange(len(ref)), best] < 1e-3) & (np.abs(out[best, 4] - ref[:, 5]) < 1e-6)
    assert same.mean() > 0.97, same.mean()


def test_lsd_signature_and_gradient_mode(building):
    img = np.ascontiguousarray(building[:128, :128])
    a = deeplsd_vk.lsd(img, 0.8, 0.6, 0.0, None, None, False)  # positional, as pytlsd
    np.testing.assert_array_equal(a, deeplsd_vk.lsd(img))
    # density_th has no effect in pytlsd (its refine step is disabled).
    np.testing.assert_array_equal(deeplsd_vk.lsd(img, density_th=0.7), a)
    # An external field: one vertical line at x = 64 (gradient angle 0 -> level-line angle).
    norm = np.zeros(img.shape, np.float32)
    angle = np.full(img.shape, -1024.0, np.float32)
    norm[10:110, 63:66] = 5.0
    angle[10:110, 63:66] = -np.pi / 2
    seg = deeplsd_vk.lsd(img.astype(np.float64), 1.0, gradnorm=norm, gradangle=angle)
    assert len(seg) >= 1
    longest = seg[np.argmax(np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]))]
    assert abs(longest[0] - longest[2]) < 1.5 and abs(longest[1] - longest[3]) > 80


@pytest.mark.parametrize(
    "kwargs, error",
    [
        (dict(img=np.zeros((32, 32, 3), np.uint8)), ValueError),
        (dict(img="building.jpg"), TypeError),
        (dict(img=np.zeros((32, 32), np.complex64)), TypeError),
        (dict(img=np.zeros((32, 32)), gradnorm=np.zeros((32, 32), np.float32)), ValueError),
        (dict(img=np.zeros((32, 32)), gradnorm=np.zeros((16, 32)), gradangle=np.zeros((16, 32))), ValueError),
        (dict(img=np.zeros((32, 32)), scale=-1.0), ValueError),
    ],
)
def test_lsd_bad_inputs(kwargs, error):
    with pytest.raises(error):
        deeplsd_vk.lsd(**kwargs)
