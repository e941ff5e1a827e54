"""Batch detection on a Dask cluster (docs/scale-out.md): each worker process builds one
Detector on first use and keeps it, images are read by the workers, and each result is written
as ``deeplsd detect --format npy`` writes it (float32 N x 5: x1, y1, x2, y2, score; byte for byte
the same file).

    from distributed import Client, LocalCluster
    from deeplsd_vk.dask import detect_files
    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        outs = detect_files(client, ["a.jpg", "b.jpg"], "out/", device="cpu", threads=1)
"""
from __future__ import annotations

import os
from typing import Dict, List, Sequence, Tuple

import numpy as np

from . import Detector, imread

_DETECTORS: Dict[Tuple, Detector] = {}  # one per worker process and option set


def _detector(options: Tuple) -> Detector:
    det = _DETECTORS.get(options)
    if det is None:
        det = _DETECTORS[options] = Detector(**dict(options))
    return det


def detect_to_file(image_path: str, out_path: str, options: Tuple = (), overwrite: bool = False) -> str:
    """Detect one image file and write its segments to out_path (.npy); runs on a worker."""
    if os.path.exists(out_path) and not overwrite:
        return out_path  # resumable, as the command: finished images are skipped
    r = _detector(options).detect(imread(image_path))
    rows = np.concatenate([r.lines.reshape(-1, 4), r.scores.reshape(-1, 1)], axis=1)
    tmp = out_path + ".part"
    with open(tmp, "wb") as f:
        np.save(f, np.ascontiguousarray(rows, dtype="<f4"))
    os.replace(tmp, out_path)
    return out_path


def output_paths(files: Sequence[str], out_dir: str) -> List[str]:
    """out_dir/<stem>.npy; stems must be unique (the command would prefix the folder names)."""
    stems = [os.path.splitext(os.path.basename(f))[0] for f in files]
    if len(set(stems)) != len(stems):
        raise ValueError("two inputs share a file name stem; give them distinct names")
    return [os.path.join(out_dir, s + ".npy") for s in stems]


def detect_files(client, files: Sequence[str], out_dir: str, overwrite: bool = False, **detector_options) -> List[str]:
    """Spread files over the client's workers; returns the output paths (in the order of files)."""
    os.makedirs(out_dir, exist_ok=True)
    outs = output_paths(files, out_dir)
    opts = tuple(sorted(detector_options.items()))
    futures = client.map(detect_to_file, list(files), outs, options=opts, overwrite=overwrite, pure=False)
    return client.gather(futures)
