"""DeepLSD-VK: DeepLSD line segments, LSD and line refinement from Python (docs/python.md).

>>> import numpy as np, deeplsd_vk
>>> det = deeplsd_vk.Detector()                   # the bundled model, CPU or Vulkan GPU
>>> lines, scores, _, _ = det.detect(image)       # uint8 or float 0-1, HxW or HxWx3 RGB
>>> segs = deeplsd_vk.lsd(gray)                   # pytlsd.lsd drop-in: float32 N x 5

Images are numpy arrays in (row, column) order; segment endpoints are (x, y) = (column, row)
with integer coordinates at pixel centres, as the ``deeplsd detect`` command writes them (lsd()
and lsd_classic() keep pytlsd's and LSD 1.6's own conventions). Errors are raised as
``deeplsd_vk.Error`` subclasses that are also ``ValueError`` (bad input or option) or
``RuntimeError`` (device, internal); a wrong array type raises ``TypeError``.
"""
from __future__ import annotations

from typing import List, NamedTuple, Optional, Sequence

import numpy as np

from . import _core
from ._core import DeviceError, Error, InputError, InternalError, UsageError

__all__ = ["Detector", "Detection", "lsd", "lsd_classic", "refine", "vanishing_points", "imread",
           "Error", "UsageError", "InputError", "DeviceError", "InternalError", "default_model_path"]
__version__ = "0.1.0"


class Detection(NamedTuple):
    """One image's result: ``lines`` float32 N x 2 x 2 ((x, y) of both endpoints), ``scores``
    float32 N (-log10 NFA, higher = more significant), and with ``fields=True`` the network's
    ``df`` (pixels) and ``af`` (radians in (0, pi)) as float32 arrays at the resolution the
    network ran at (the image's, unless max_side shrank it); else None."""
    lines: np.ndarray
    scores: np.ndarray
    df: Optional[np.ndarray]
    af: Optional[np.ndarray]


def _array(a, name: str) -> np.ndarray:
    if not isinstance(a, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, got {type(a).__name__}")
    return a


def _to_gray_u8(image, name: str = "image") -> np.ndarray:
    """uint8 or float (0-1) image, H x W, H x W x 1 or H x W x 3 (RGB) -> C-contiguous uint8 H x W."""
    a = _array(image, name)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)):
        raise InputError(f"{name} must be H x W (gray) or H x W x 3 (RGB), got shape {a.shape}")
    if a.dtype == np.uint8:
        pass
    elif np.issubdtype(a.dtype, np.floating):
        if not np.all(np.isfinite(a)) or a.min(initial=0.0) < 0.0 or a.max(initial=0.0) > 1.0:
            raise InputError(f"{name}: float images must hold finite values in [0, 1]")
        a = np.rint(a * 255.0).astype(np.uint8)  # the network reads uint8 / 255
    else:
        raise TypeError(f"{name} has dtype {a.dtype}; pass uint8 (0-255) or float (0-1)")
    a = np.ascontiguousarray(a)
    return _core.rgb_to_gray(a) if a.ndim == 3 else a


def _to_lsd_image(img, name: str = "img") -> np.ndarray:
    a = _array(img, name)
    if a.ndim != 2:
        raise InputError(f"{name} must be a 2-D gray image, got shape {a.shape}")
    if not (a.dtype == np.uint8 or np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise TypeError(f"{name} has dtype {a.dtype}; pass a real-valued gray image (0-255)")
    return np.ascontiguousarray(a, dtype=np.float32)


def _to_segments(lines, name: str = "lines") -> np.ndarray:
    """N x 2 x 2, N x 4 or N x 5+ (x1, y1, x2, y2, ...) -> float64 N x 4."""
    a = _array(lines, name)
    if not np.issubdtype(a.dtype, np.number):
        raise TypeError(f"{name} has dtype {a.dtype}; pass numbers")
    if a.ndim == 3 and a.shape[1:] == (2, 2):
        a = a.reshape(-1, 4)
    elif a.ndim == 2 and a.shape[1] >= 4:
        a = a[:, :4]
    else:
        raise InputError(f"{name} must be N x 2 x 2 or N x 4 (x1, y1, x2, y2), got shape {a.shape}")
    return np.ascontiguousarray(a, dtype=np.float64)


def _to_field(f, name: str, shape=None) -> np.ndarray:
    a = _array(f, name)
    if a.ndim != 2 or (shape is not None and a.shape != shape):
        raise InputError(f"{name} must be a 2-D array of shape {shape}, got {a.shape}")
    if not np.issubdtype(a.dtype, np.floating):
        raise TypeError(f"{name} has dtype {a.dtype}; pass float32 or float64")
    return np.ascontiguousarray(a, dtype=np.float32)


class Detector:
    """The DeepLSD detector: network (DF/AF) -> LSD on the surrogate gradient -> filter -> fits.

    ``Detector(weights=None, device="auto", **options)``

    weights: a .dlsd file (``deeplsd convert-weights`` makes one from the official checkpoints);
      None = the bundled model.
    device: "auto" (a Vulkan GPU if there is one, else the CPU engine), "cpu", "reference",
      "vulkan" or "vulkan:<index|name>".
    options: the ``deeplsd detect`` options as keywords, named like the flags without dashes
      (``--grad-thresh 3`` -> ``grad_thresh=3``, ``--no-df-fit`` -> ``df_fit=False``,
      ``--no-grad-nfa`` -> ``grad_nfa=False``, ``--no-vp`` -> ``refine_vps=False``):
      %s.
      Defaults are the command's (max_side=4096 included), so both give the same lines.
      ``reference_pipeline=True`` (``--reference-pipeline``) first sets the reference's
      settings, which the other keywords may then override (``Detector.reference``).

    A Detector may be used from several threads (calls are serialized); for parallel work make
    one per thread. The GIL is released while it computes.
    """

    def __init__(self, weights: Optional[str] = None, device: str = "auto", **options):
        self._impl = _core.Detector(str(weights) if weights is not None else "", device, options)

    @classmethod
    def reference(cls, weights: Optional[str] = None, device: str = "auto", **options) -> "Detector":
        """The reference DeepLSD pipeline after the network (no DF or gradient fit, raw-image
        validation, gradient threshold 3, the AF-only filter: ``deeplsd detect
        --reference-pipeline``); keyword options override single settings of it."""
        return cls(weights, device, reference_pipeline=True, **options)

    @property
    def options(self) -> dict:
        """The effective options (weights path, device and every keyword option)."""
        return self._impl.options()

    @property
    def backend(self) -> str:
        """The network backend in use, e.g. "cpu" or "vulkan:<device>"."""
        return self._impl.backend

    def detect(self, image: np.ndarray, fields: bool = False) -> Detection:
        """Segments of one image (uint8 0-255 or float 0-1; H x W gray or H x W x 3 RGB; any
        strides). Returns a Detection (lines, scores, df, af); df and af only with fields=True."""
        return Detection(*self._impl.detect(_to_gray_u8(image), bool(fields)))

    def detect_batch(self, images: Sequence[np.ndarray], fields: bool = False) -> List[Detection]:
        """detect() of each image, in order."""
        return [self.detect(im, fields) for im in images]

    def __repr__(self) -> str:
        return f"deeplsd_vk.Detector(backend={self.backend!r})"


Detector.__doc__ = Detector.__doc__ % ", ".join(_core.option_names())


def lsd(img, scale=0.8, sigma_scale=0.6, density_th=0.0, gradnorm=None, gradangle=None, grad_nfa=False):
    """pytlsd.lsd drop-in: LSD as pytlsd implements it (deeplsd-facts.md 4), same signature and
    output, quirks included: float32 N x 5 = x1, y1, x2, y2 and **p** (the angle precision, not
    -log10 NFA) in pytlsd's coordinates (no +0.5; divided by scale). density_th has no effect, as
    in pytlsd. gradnorm / gradangle (same shape as img, angle = level-line angle, -1024 =
    undefined) replace the image gradient; grad_nfa=True then validates on the image gradient."""
    im = _to_lsd_image(img)
    if (gradnorm is None) != (gradangle is None):
        raise InputError("lsd: give both gradnorm and gradangle or neither")
    n = a = None
    if gradnorm is not None:
        n = _to_field(gradnorm, "gradnorm", im.shape)
        a = _to_field(gradangle, "gradangle", im.shape)
    return _core.lsd(im, float(scale), float(sigma_scale), float(density_th), n, a, bool(grad_nfa))


def lsd_classic(img, scale=0.8, sigma_scale=0.6, quant=2.0, ang_th=22.5, log_eps=0.0, density_th=0.7,
                n_bins=1024):
    """LSD 1.6 (von Gioi et al., IPOL 2012) with its parameters; float32 N x 7 = x1, y1, x2, y2,
    width, p, -log10(NFA), in LSD 1.6's own coordinates (integer = pixel centre, its +0.5)."""
    return _core.lsd_classic(_to_lsd_image(img), float(scale), float(sigma_scale), float(quant), float(ang_th),
                             float(log_eps), float(density_th), int(n_bins))


def refine(lines, image, df, af, preset="refiner", use_vps=True, lambda_df=None, lambda_angle=None,
           lambda_vp=None, vp_threshold=1.0, df_fit=False, grad_fit=False, threads=2, seed=0):
    """DeepLSD's refinement of any segments against DF/AF (``deeplsd refine``; docs/refine.md).

    lines: N x 2 x 2, N x 4 or N x 5 (pytlsd) in pixel-centre coordinates of the fields;
    image: the image (as for detect; None = af is used unoriented); df, af: H x W float fields
    (e.g. from ``Detector.detect(image, fields=True)``). preset "refiner" (raw DF, lambda_vp 0.2)
    or "deeplsd" (DF^(1/4), lambda_vp 0.5). Returns (lines float32 N x 2 x 2, vp_index int N
    (-1 = none), vps float64 K x 3 homogeneous)."""
    segs = _to_segments(lines)
    dff = _to_field(df, "df")
    aff = _to_field(af, "af", dff.shape)
    gray = None
    if image is not None:
        gray = _to_gray_u8(image)
        if gray.shape != dff.shape:
            raise InputError(f"image is {gray.shape} but the fields are {dff.shape}")
    out, assignment, vps = _core.refine(segs, gray, dff, aff, preset, bool(use_vps), lambda_df, lambda_angle,
                                        lambda_vp, float(vp_threshold), bool(df_fit), bool(grad_fit),
                                        int(threads), int(seed))
    return (out.reshape(-1, 2, 2).astype(np.float32), np.asarray(assignment, dtype=np.int32),
            np.asarray(vps, dtype=np.float64).reshape(-1, 3))


def vanishing_points(lines, threshold=1.0, min_support=10, max_vps=0, seed=0):
    """Vanishing points of segments (``deeplsd vp``): returns (vps float64 K x 3 homogeneous
    [x, y, w], w = 0 at infinity; assignment int32 N, -1 = none)."""
    vps, assignment = _core.vanishing_points(_to_segments(lines), float(threshold), int(min_support),
                                             int(max_vps), int(seed))
    return vps, np.asarray(assignment, dtype=np.int32)


def imread(path) -> np.ndarray:
    """An image file as uint8 H x W gray, read exactly as the ``deeplsd`` command reads it
    (OpenCV IMREAD_GRAYSCALE)."""
    return _core.imread(str(path))


def default_model_path() -> str:
    """The bundled model's path (or $DLSD_MODEL)."""
    return _core.default_model_path()
