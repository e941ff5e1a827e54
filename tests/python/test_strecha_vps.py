"""bench/vpdev/strecha_vps.py fit: the multi-view direction fit on synthetic views with exact
segments (the oracle: the directions that made them), and the York Urban files it writes."""
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "..", "bench", "vpdev", "strecha_vps.py")


def rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def make_views(tmp, rng, dirs, n_views=4, per_dir=(40, 25, 12)):
    K = np.array([[690.0, 0, 383.5], [0, 690.0, 255.5], [0, 0, 1]])
    cams = {}
    os.makedirs(os.path.join(tmp, "lines"))
    for v in range(n_views):
        # Camera looking at the origin from a random point on a sphere (Strecha: P = K [R^T | -R^T C]).
        C = rng.normal(size=3)
        C = 8 * C / np.linalg.norm(C)
        z = -C / np.linalg.norm(C)
        x = np.cross(z, rng.normal(size=3))
        x /= np.linalg.norm(x)
        R = np.c_[x, np.cross(z, x), z]  # columns: camera axes in the world
        segs = []
        for d, count in zip(dirs, per_dir):
            while sum(1 for s in segs if s[4] is d) < count:
                X = rng.uniform(-2, 2, size=3)
                ends = [X, X + rng.uniform(0.3, 1.2) * d]
                pts = []
                for E in ends:
                    c = R.T @ (E - C)
                    pts.append((K @ c)[:2] / c[2])
                p, q = pts
                if all(0 <= t[0] < 768 and 0 <= t[1] < 512 for t in pts) and np.hypot(*(q - p)) > 20:
                    segs.append((p[0], p[1], q[0], q[1], d))
        for _ in range(30):  # clutter: segments towards no direction
            p = rng.uniform([0, 0], [768, 512])
            q = p + rng.uniform(-60, 60, size=2)
            segs.append((p[0], p[1], q[0], q[1], None))
        iid = f"scene_{v:04d}"
        lines = [[float(t) for t in s[:4]] for s in segs]
        json.dump({"width": 768, "height": 512, "lines": lines, "scores": [1.0] * len(lines)},
                  open(os.path.join(tmp, "lines", iid + ".json"), "w"))
        cams[iid] = {"scene": "scene", "K": K.tolist(), "R": R.tolist(), "size": [768, 512]}
    json.dump(cams, open(os.path.join(tmp, "cameras.json"), "w"))
    return K, cams


def test_fit_recovers_the_directions_and_writes_york_urban_files(tmp_path):
    rng = np.random.default_rng(3)
    dirs = [d / np.linalg.norm(d) for d in rotation(rng).T]  # an orthogonal triple
    K, cams = make_views(str(tmp_path), rng, dirs)
    subprocess.run([sys.executable, TOOL, "fit", str(tmp_path), str(tmp_path / "lines"), "--iterations", "400"],
                   check=True, capture_output=True)
    rep = json.load(open(tmp_path / "directions.json"))["scene"]
    found = [np.array(d) for d in rep["directions"]]
    # Each direction is found within 0.05 deg: a clutter segment that passes within the threshold
    # pulls the fit by about 0.01 deg (clutter may also add weaker directions of its own).
    for d in dirs:
        assert min(np.degrees(np.arccos(min(1.0, abs(d @ f)))) for f in found) < 0.05
    # Each view's file holds d' with K0 diag(1, -1, 1) d' = the view's VP K R^T d (York Urban layout).
    cam = dict(l.split()[:2] for l in open(tmp_path / "camera.txt") if not l.startswith("#"))
    K0 = np.array([[float(cam["focal_px"]), 0, float(cam["pp_x"]) - 1],
                   [0, float(cam["focal_px"]), float(cam["pp_y"]) - 1], [0, 0, 1]])
    for iid, c in cams.items():
        rows = [list(map(float, l.split())) for l in open(tmp_path / "gt" / f"{iid}_GroundTruthVP_CamParams.txt")
                if not l.startswith("#")]
        files = np.array(rows).T
        R = np.array(c["R"])
        vps = [K0 @ np.diag([1.0, -1.0, 1.0]) @ f for f in files]
        for d in dirs:  # each direction has support in each view here, so each view's file holds it
            w = K @ R.T @ d
            best = max(abs((v / np.linalg.norm(v)) @ (w / np.linalg.norm(w))) for v in vps)
            assert best > 1 - 1e-6
