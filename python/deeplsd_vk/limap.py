"""LIMAP drop-in: a detector with the contract of LIMAP's DeepLSD detector (docs/python.md).

LIMAP (cvg/limap, limap/line2d/DeepLSD/deeplsd.py and base_detector.py) calls
``detect(camview)`` and expects a numpy array N x 5 (x1, y1, x2, y2, score) with the segment
length as score; its pipeline then keeps the ``max_num_2d_segs`` (3000) longest segments and
stores them as ``segments/segments_{img_id}.txt``: the count on the first line, then one
``x1 y1 x2 y2`` row per segment. Its DeepLSD settings are the reference pipeline (grad_nfa on,
normal filtering, gradient threshold 3), i.e. ``Detector.reference()``.

Coordinates follow DeepLSD's output frame (pytlsd's: our pixel-centre coordinates + 0.5), which
is what LIMAP's cameras were used with; pass ``frame="center"`` for this project's own frame.

    from deeplsd_vk.limap import DeepLSDDetector
    segs = DeepLSDDetector().detect(gray_uint8_image)     # or a LIMAP CameraView
"""
from __future__ import annotations

import os
from typing import Dict, Iterable, Optional, Tuple, Union

import numpy as np

from . import Detector

#: DeepLSD's output frame relative to this project's pixel-centre frame (docs/detect.md).
PYTLSD_OFFSET = 0.5


def _shift(frame: str) -> float:
    if frame not in ("pytlsd", "center"):
        raise ValueError(f"frame must be 'pytlsd' or 'center', got {frame!r}")
    return PYTLSD_OFFSET if frame == "pytlsd" else 0.0


def _option(options, name, default):
    if options is None:
        return default
    if isinstance(options, dict):
        return options.get(name, default)
    return getattr(options, name, default)


class DeepLSDDetector:
    """LIMAP-compatible DeepLSD detector.

    options: LIMAP's detector options (a namedtuple or dict with ``set_gray``,
    ``max_num_2d_segs``, ``weight_path``) or None for its defaults (True, 3000, None).
    weights / device / detector_options: as ``deeplsd_vk.Detector``; the defaults are LIMAP's
    DeepLSD settings (the reference pipeline). ``weight_path`` is not used: LIMAP points it at
    the PyTorch checkpoint, which ``deeplsd convert-weights`` turns into a .dlsd for ``weights``.
    """

    def __init__(self, options=None, weights: Optional[str] = None, device: str = "auto", frame: str = "pytlsd",
                 **detector_options):
        self.set_gray = _option(options, "set_gray", True)
        self.max_num_2d_segs = _option(options, "max_num_2d_segs", 3000)
        self.offset = _shift(frame)
        self.net = Detector.reference(weights, device, **detector_options)

    def get_module_name(self) -> str:
        return "deeplsd"

    def detect(self, camview) -> np.ndarray:
        """N x 5 float32 (x1, y1, x2, y2, length) of a LIMAP CameraView (``read_image``) or an image array."""
        img = camview.read_image(set_gray=True) if hasattr(camview, "read_image") else camview
        lines = self.net.detect(np.asarray(img) if not isinstance(img, np.ndarray) else img).lines + self.offset
        length = np.linalg.norm(lines[:, 0] - lines[:, 1], axis=1, keepdims=True)
        return np.concatenate([lines.reshape(-1, 4), length], axis=1).astype(np.float32)

    @staticmethod
    def take_longest_k(segs: np.ndarray, max_num_2d_segs: Optional[int] = 3000) -> np.ndarray:
        """The max_num_2d_segs longest segments, longest first (None or -1: all, unchanged)."""
        if max_num_2d_segs is None or max_num_2d_segs == -1 or segs.shape[0] <= max_num_2d_segs:
            return segs
        sq = (segs[:, 2] - segs[:, 0]) ** 2 + (segs[:, 3] - segs[:, 1]) ** 2
        return segs[np.argsort(sq)[::-1][:max_num_2d_segs]]

    @staticmethod
    def get_segments_folder(output_folder: str) -> str:
        return os.path.join(output_folder, "segments")

    @staticmethod
    def save_segments(seg_folder: str, img_id: int, segs: np.ndarray) -> str:
        """LIMAP's segments_{img_id}.txt: the count, then x1 y1 x2 y2 per row (no score)."""
        path = os.path.join(seg_folder, f"segments_{img_id}.txt")
        with open(path, "w") as f:
            f.write(f"{segs.shape[0]}\n")
            for s in segs:
                f.write(f"{s[0]:.10g} {s[1]:.10g} {s[2]:.10g} {s[3]:.10g}\n")
        return path

    @staticmethod
    def read_segments(seg_folder: str, img_id: int) -> np.ndarray:
        with open(os.path.join(seg_folder, f"segments_{img_id}.txt")) as f:
            n = int(f.readline())
            rows = np.loadtxt(f, ndmin=2) if n else np.zeros((0, 4))
        if rows.shape != (n, 4):
            raise ValueError(f"segments_{img_id}.txt: {rows.shape[0]} rows for a count of {n}")
        return rows

    def detect_all_images(self, output_folder: str,
                          images: Union[Dict[int, np.ndarray], Iterable[Tuple[int, np.ndarray]]],
                          skip_exists: bool = False) -> Dict[int, np.ndarray]:
        """Detect, keep the longest max_num_2d_segs and save per image, as LIMAP's pipeline does;
        returns {img_id: N x 4} read back from the files."""
        seg_folder = self.get_segments_folder(output_folder)
        os.makedirs(seg_folder, exist_ok=True)
        items = images.items() if isinstance(images, dict) else images
        out = {}
        for img_id, img in items:
            if not (skip_exists and os.path.exists(os.path.join(seg_folder, f"segments_{img_id}.txt"))):
                segs = self.take_longest_k(self.detect(img), self.max_num_2d_segs)
                self.save_segments(seg_folder, img_id, segs)
            out[img_id] = self.read_segments(seg_folder, img_id)
        return out
