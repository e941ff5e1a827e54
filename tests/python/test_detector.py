# deeplsd_vk.Detector: equal to the CLI, input handling, errors, threads, leaks.
import json
import subprocess
import threading

import numpy as np
import pytest

import deeplsd_vk
from conftest import write_pgm


@pytest.fixture(scope="module")
def crop(building):
    # A non-contiguous view (every other column of a crop): the module must copy it correctly.
    return building[40:232, 60:444:2]


@pytest.fixture(scope="module")
def det():
    return deeplsd_vk.Detector(device="cpu", threads=2)


def cli_detect(exe, tmp_path, gray, *flags):
    img = tmp_path / "img.pgm"
    write_pgm(img, np.ascontiguousarray(gray))
    out = {}
    for ext in ("npy", "json"):
        p = tmp_path / f"out.{ext}"
        subprocess.run([str(exe), "detect", str(img), "-o", str(p), "--device", "cpu", "-q", "--overwrite", *flags],
                       check=True, capture_output=True)
        out[ext] = p
    rows = np.load(out["npy"])  # N x 5: x1, y1, x2, y2, score
    return rows[:, :4].reshape(-1, 2, 2), json.loads(out["json"].read_text())


def test_equals_cli(det, crop, deeplsd_bin, tmp_path):
    assert not crop.flags.c_contiguous
    lines, scores, df, af = det.detect(crop)
    assert df is None and af is None
    assert lines.dtype == np.float32 and lines.shape[1:] == (2, 2) and scores.dtype == np.float32
    assert len(lines) > 20
    cli_lines, cli_json = cli_detect(deeplsd_bin, tmp_path, crop)
    np.testing.assert_array_equal(lines, cli_lines)  # bit for bit
    np.testing.assert_allclose(scores, np.float32(cli_json["scores"]), rtol=1e-6)  # JSON: 9 digits


def test_reference_equals_cli(crop, deeplsd_bin, tmp_path):
    ref = deeplsd_vk.Detector.reference(device="cpu")
    o = ref.options
    assert (o["df_fit"], o["grad_fit"], o["extend_ends"], o["nfa_sigma"], o["grad_thresh"], o["filter_image_angle"],
            o["faint_edges"], o["faint_min_length"], o["faint_min_score"], o["valley_max_df"]) == (
                False, False, False, 0.0, 3.0, False, False, 0.0, 0.0, 0.0)
    lines = ref.detect(crop).lines
    cli_lines, _ = cli_detect(deeplsd_bin, tmp_path, crop, "--reference-pipeline")
    np.testing.assert_array_equal(lines, cli_lines)
    flags, _ = cli_detect(deeplsd_bin, tmp_path, crop, "--no-df-fit", "--no-grad-fit", "--no-extend", "--nfa-sigma",
                          "0", "--grad-thresh", "3", "--reference-filter", "--faint-min-length", "0",
                          "--faint-min-score", "0", "--valley-max-df", "0")
    np.testing.assert_array_equal(lines, flags)  # the preset is these nine flags
    by_keywords = deeplsd_vk.Detector(device="cpu", df_fit=False, grad_fit=False, extend_ends=False, nfa_sigma=0.0,
                                      grad_thresh=3.0, filter_image_angle=False, faint_min_length=0.0,
                                      faint_min_score=0.0, valley_max_df=0.0)
    np.testing.assert_array_equal(by_keywords.detect(crop).lines, lines)  # the keyword is --reference-filter
    # keywords override single settings of the preset, as before
    assert deeplsd_vk.Detector.reference(device="cpu", grad_thresh=3.75).options["grad_thresh"] == 3.75
    with pytest.raises(TypeError):
        deeplsd_vk.Detector(device="cpu", reference_pipeline="yes")


def test_faint_edges_equals_cli(crop, deeplsd_bin, tmp_path):
    faint = deeplsd_vk.Detector(device="cpu", faint_edges=True)
    assert faint.options["faint_edges"] is True
    cli_lines, _ = cli_detect(deeplsd_bin, tmp_path, crop, "--faint-edges")
    lines = faint.detect(crop).lines
    np.testing.assert_array_equal(lines, cli_lines)
    # On the crop at 15 % of its contrast (edges of 5-35 grey levels): more lines than the blur's
    # validation alone, and than the default (which gives the faint validation only to long
    # segments and to short ones of high score). On the crop itself the counts may tie: which of
    # its few faint lines pass depends on the CPU engine's rounding (AVX-512 Winograd or not).
    low = np.rint(crop * 0.15 + 100).astype(np.uint8)
    blur_only = deeplsd_vk.Detector(device="cpu", faint_min_length=0.0, faint_min_score=0.0)
    default = deeplsd_vk.Detector(device="cpu")
    n_faint = len(faint.detect(low).lines)
    assert n_faint > len(default.detect(low).lines) >= len(blur_only.detect(low).lines) > 0


def test_options_as_keywords(crop):
    few = deeplsd_vk.Detector(device="cpu", max_lines=5, filtering="strict", grad_nfa=False)
    assert few.options["max_lines"] == 5 and few.options["filtering"] == "strict"
    assert few.options["grad_nfa"] is False
    r = few.detect(crop)
    assert len(r.lines) == 5 == len(r.scores)
    assert np.all(np.diff(np.sort(r.scores)) >= 0)


def test_input_kinds_agree(det, crop):
    base = det.detect(crop).lines
    c = np.ascontiguousarray(crop)
    np.testing.assert_array_equal(det.detect(c).lines, base)
    np.testing.assert_array_equal(det.detect(c.astype(np.float32) / 255).lines, base)  # float 0-1
    np.testing.assert_array_equal(det.detect(c.astype(np.float64) / 255).lines, base)
    np.testing.assert_array_equal(det.detect(np.dstack([c, c, c])).lines, base)  # gray RGB
    np.testing.assert_array_equal(det.detect(c[:, :, None]).lines, base)  # H x W x 1
    fortran = np.asfortranarray(c)
    np.testing.assert_array_equal(det.detect(fortran).lines, base)
    flipped = c[::-1, ::-1]  # negative strides
    assert len(det.detect(flipped).lines) > 0


def test_rgb_order(det):
    # RGB, not OpenCV's BGR: pure red weighs 0.299 (76), pure blue 0.114 (29).
    red = np.zeros((16, 16, 3), np.uint8)
    red[..., 0] = 255
    assert deeplsd_vk._core.rgb_to_gray(red)[0, 0] == 76
    assert deeplsd_vk._core.rgb_to_gray(red[..., ::-1].copy())[0, 0] == 29


def test_fields(det, crop):
    r = det.detect(crop, fields=True)
    assert r.df.shape == crop.shape and r.af.shape == crop.shape
    assert r.df.dtype == np.float32 and r.df.flags.c_contiguous
    assert 0 < r.df.min() and r.df.max() <= 5.0001
    assert 0 <= r.af.min() and r.af.max() <= np.float32(np.pi)


def test_detect_batch(det, crop):
    c = np.ascontiguousarray(crop)
    out = det.detect_batch([c, c[:100, :100]])
    assert len(out) == 2
    np.testing.assert_array_equal(out[0].lines, det.detect(c).lines)


@pytest.mark.parametrize(
    "image, error",
    [
        ([[0, 1], [2, 3]], TypeError),  # not an array
        (np.zeros((32, 32), np.int32), TypeError),
        (np.zeros((32, 32), bool), TypeError),
        (np.zeros((32, 32, 4), np.uint8), ValueError),
        (np.zeros((2, 32, 32, 3), np.uint8), ValueError),
        (np.full((32, 32), 2.0), ValueError),  # float outside [0, 1]
        (np.full((32, 32), np.nan, np.float32), ValueError),
        (np.zeros((4, 4), np.uint8), ValueError),  # below the network's 8 x 8
    ],
)
def test_bad_images(det, image, error):
    with pytest.raises(error) as e:
        det.detect(image)
    assert str(e.value)


def test_errors_by_kind():
    assert issubclass(deeplsd_vk.InputError, ValueError) and issubclass(deeplsd_vk.UsageError, ValueError)
    assert issubclass(deeplsd_vk.DeviceError, RuntimeError) and issubclass(deeplsd_vk.InputError, deeplsd_vk.Error)
    with pytest.raises(TypeError, match="unexpected keyword argument 'grad_tresh'"):
        deeplsd_vk.Detector(grad_tresh=3)
    with pytest.raises(TypeError, match="max_lines"):
        deeplsd_vk.Detector(max_lines="many")
    with pytest.raises(deeplsd_vk.UsageError, match="min_length"):
        deeplsd_vk.Detector(min_length=-1)
    with pytest.raises(deeplsd_vk.UsageError, match="unknown device"):
        deeplsd_vk.Detector(device="tpu")
    with pytest.raises(deeplsd_vk.InputError, match="nope.dlsd"):
        deeplsd_vk.Detector(weights="/nonexistent/nope.dlsd")
    with pytest.raises(deeplsd_vk.InputError, match="missing.png"):
        deeplsd_vk.imread("/nonexistent/missing.png")


def test_device_error_is_runtime_error():
    try:
        deeplsd_vk.Detector(device="vulkan:no-such-device-xyz")
    except deeplsd_vk.DeviceError as e:
        assert isinstance(e, RuntimeError) and "no-such-device-xyz" in str(e) or str(e)
    except deeplsd_vk.UsageError:
        pytest.fail("a missing device must be a DeviceError")
    else:
        pytest.skip("a Vulkan device matched the name")


def test_threads(crop):
    images = [np.ascontiguousarray(crop), np.ascontiguousarray(crop[::-1]), np.ascontiguousarray(crop[:, ::-1])]
    serial_det = deeplsd_vk.Detector(device="cpu", threads=1)
    expect = [serial_det.detect(im).lines for im in images]
    got = [None] * (2 * len(images))
    shared = deeplsd_vk.Detector(device="cpu", threads=1)

    def work(k):
        own = deeplsd_vk.Detector(device="cpu", threads=1)
        for i, im in enumerate(images):
            got[k * len(images) + i] = (own if k == 0 else shared).detect(im).lines

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(2):
        for i in range(len(images)):
            np.testing.assert_array_equal(got[k * len(images) + i], expect[i])


def rss_kib():
    with open("/proc/self/statm") as f:
        import os
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def test_no_leak_over_200_calls(building):
    det = deeplsd_vk.Detector(device="cpu", threads=1)
    img = np.ascontiguousarray(building[:64, :96])
    for _ in range(20):
        det.detect(img, fields=True)
    before = rss_kib()
    for _ in range(200):
        det.detect(img, fields=True)
    grown = rss_kib() - before
    # One call's outputs are ~50 KiB (two 64 x 96 fields): 200 leaked results would be ~10 MiB.
    assert grown < 4096, f"RSS grew by {grown} KiB over 200 calls"


def test_help_is_useful():
    doc = deeplsd_vk.Detector.__doc__
    for word in ("weights", "device", "grad_thresh", "max_side", "refine"):
        assert word in doc


def test_gil_released_while_detecting(building):
    # A Python thread keeps looping while another one detects; with the GIL held through the
    # C++ call it would stand still for a whole detection.
    import time

    det = deeplsd_vk.Detector(device="cpu", threads=1)
    img = np.ascontiguousarray(building[:384, :384])
    t0 = time.perf_counter()
    det.detect(img)
    one = time.perf_counter() - t0
    done = threading.Event()

    def work():
        for _ in range(3):
            det.detect(img)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    last, gap = time.perf_counter(), 0.0
    while not done.is_set():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    t.join()
    assert gap < 0.5 * one, f"the main thread stood still {gap:.3f} s; one detection takes {one:.3f} s"


def test_memory_limit_tiles_give_the_same_lines(building, det):
    # 64 MiB cannot hold the 868x600 forward on the CPU engine (about 400 B/px): it runs in tiles,
    # whose fields equal the untiled ones, so the lines are the same; rank="length" keeps the longest.
    img = np.ascontiguousarray(building[:, :600])
    whole = det.detect(img)
    tiled = deeplsd_vk.Detector(device="cpu", threads=2, memory_limit=64 << 20).detect(img)
    np.testing.assert_array_equal(tiled.lines, whole.lines)
    longest = deeplsd_vk.Detector(device="cpu", threads=2, max_lines=10, rank="length").detect(img)
    lengths = np.linalg.norm(whole.lines[:, 1] - whole.lines[:, 0], axis=1)
    got = np.linalg.norm(longest.lines[:, 1] - longest.lines[:, 0], axis=1)
    np.testing.assert_allclose(np.sort(got), np.sort(lengths)[-10:], rtol=0, atol=1e-4)
    with pytest.raises(ValueError, match="smallest limit that works"):
        deeplsd_vk.Detector(device="cpu", memory_limit=1 << 20).detect(img)


def test_type_stub_lists_every_option():
    # The stub (py.typed) is what editors and mypy see: every keyword Detector accepts must be in it.
    import ast
    import pathlib

    stub = pathlib.Path(deeplsd_vk.__file__).with_name("__init__.pyi")
    tree = ast.parse(stub.read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Detector")
    init = next(n for n in cls.body if isinstance(n, ast.FunctionDef) and n.name == "__init__")
    stubbed = {a.arg for a in init.args.kwonlyargs}
    accepted = set(deeplsd_vk.Detector(device="cpu").options) - {"weights", "device"}
    assert accepted | {"reference_pipeline"} == stubbed
