"""glue-factory drop-in: a model with the contract of glue-factory's DeepLSD wrapper
(cvg/glue-factory, gluefactory/models/lines/deeplsd.py; docs/python.md).

``model({"image": B x C x H x W in [0, 1]})`` (C = 1, or 3 RGB turned to gray with weights
0.299 / 0.587 / 0.114) returns ``lines`` (B x N x 2 x 2, (x, y)), ``line_scores`` (the square
root of the length) and ``valid_lines`` (bool). Segments shorter than ``min_length`` (15) are
dropped; ``max_num_lines`` keeps the best scores (sorted, best first); ``force_num_lines`` pads
with zeros to exactly max_num_lines. As in glue-factory, the outputs are batched arrays when
B = 1 or force_num_lines, else lists of per-image numpy arrays. The batched arrays are torch
tensors (on the input's device) when torch can be imported, numpy arrays otherwise. The DeepLSD settings are
the reference pipeline (``Detector.reference()``), with DeepLSD's output frame (``frame``).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from . import Detector
from .limap import _shift

try:  # optional: glue-factory runs on torch, this module does not need it
    import torch
except ImportError:  # pragma: no cover - depends on the machine
    torch = None


class DeepLSD:
    default_conf = {"min_length": 15, "max_num_lines": None, "force_num_lines": False}
    required_data_keys = ["image"]

    def __init__(self, conf: Optional[dict] = None, weights: Optional[str] = None, device: str = "auto",
                 frame: str = "pytlsd", **detector_options):
        self.conf = dict(self.default_conf)
        self.conf.update({k: v for k, v in (conf or {}).items() if k in self.default_conf})
        if self.conf["force_num_lines"] and self.conf["max_num_lines"] is None:
            raise ValueError("force_num_lines needs max_num_lines")
        self.offset = _shift(frame)
        self.net = Detector.reference(weights, device, **detector_options)

    def __call__(self, data: dict) -> dict:
        return self.forward(data)

    def _one(self, gray01: np.ndarray):
        segs = self.net.detect(gray01).lines + self.offset
        lengths = np.linalg.norm(segs[:, 0] - segs[:, 1], axis=1)
        keep = lengths >= self.conf["min_length"]
        segs, scores = segs[keep], np.sqrt(lengths[keep]).astype(np.float32)
        n_max = self.conf["max_num_lines"]
        if n_max is not None:
            order = np.argsort(-scores, kind="stable")[:n_max]
            segs, scores = segs[order], scores[order]
        valid = np.ones(len(segs), bool)
        if self.conf["force_num_lines"]:
            pad = n_max - len(segs)
            segs = np.concatenate([segs, np.zeros((pad, 2, 2), np.float32)])
            scores = np.concatenate([scores, np.zeros(pad, np.float32)])
            valid = np.concatenate([valid, np.zeros(pad, bool)])
        return segs.astype(np.float32), scores, valid

    def forward(self, data: dict) -> dict:
        image = data["image"]
        device = None
        if torch is not None and isinstance(image, torch.Tensor):
            device = image.device
            image = image.detach().cpu().numpy()
        image = np.asarray(image)
        if image.ndim != 4 or image.shape[1] not in (1, 3):
            raise ValueError(f"image must be B x C x H x W with C = 1 or 3, got shape {image.shape}")
        if image.shape[1] == 3:
            image = np.tensordot(np.array([0.299, 0.587, 0.114], image.dtype), image, axes=([0], [1]))
        else:
            image = image[:, 0]
        image = np.clip(image, 0.0, 1.0)  # the weighted sum may round a hair above 1
        per_image = [self._one(im) for im in image]
        lines, scores, valid = (list(x) for x in zip(*per_image))
        batched = len(per_image) == 1 or self.conf["force_num_lines"]
        if batched:
            lines, scores, valid = np.stack(lines), np.stack(scores), np.stack(valid)
        if batched and torch is not None:  # glue-factory leaves the per-image lists as numpy
            lines = torch.as_tensor(lines, dtype=torch.float, device=device)
            scores = torch.as_tensor(scores, dtype=torch.float, device=device)
            valid = torch.as_tensor(valid, dtype=torch.bool, device=device)
        return {"lines": lines, "line_scores": scores, "valid_lines": valid}
