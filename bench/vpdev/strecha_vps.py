#!/usr/bin/python3
"""Vanishing-point ground truth for the Strecha scenes from their ground-truth cameras (issue 23).

York Urban is the only real set with VP ground truth here, and it is held out. The Strecha scenes
(../shared/data/train/strecha) have exact cameras (K, R, centre per image), so the scene's
dominant 3-D directions can be fitted once over all of a scene's views and projected into every
image: a real-image VP development set in the York Urban layout, which `deeplsd eval DIR` scores.

  strecha_vps.py resize STRECHA OUT [--width 768]
      writes OUT/images/<scene>_<n>.jpg (INTER_AREA) and OUT/cameras.json (K, R per image)
  strecha_vps.py draw OUT ID LINES_DIR... -o PNG
      the view's segments coloured by the direction they support (a check of the fit by eye)
  strecha_vps.py fit OUT LINES_DIR... [--min-support 8]
      fits each scene's directions to the segments of LINES_DIR/<id>.json (pixel-centre frame,
      as `deeplsd detect` / `deeplsd lsd --classic` write them; pool several detectors so that
      the ground truth favours none) and writes OUT/camera.txt, OUT/gt/<id>_GroundTruthVP_CamParams.txt,
      OUT/gt/<id>_lines.txt and OUT/directions.json (the fit's report).

Multi-view fit (per scene): a 3-D direction d projects into view j at v_j = K R_j^T d (Strecha's
P = K [R^T | -R^T C]). A segment supports d in view j when its d_VP residual to v_j (half its
length times the sine of the angle between it and the direction to v_j; refine::vp_residual) is
below --threshold px. RANSAC draws two segments of one view (d = R K^-1 (l1 x l2)) and scores
the summed length of supporting segments over all views; the best is refitted as the null vector
of sum w n n^T over its supporting segments' interpretation-plane normals n = R K^T l (world
frame), supporting segments removed, and the next direction drawn, until one is supported by
less than --min-share of the first's length. A view's ground truth is every direction with at
least --min-support supporting segments in it (a direction seen edge-on or out of view has few).
The eval unprojects with one focal; the files hold d' = diag(1,-1,1) K0^-1 v_j, so that the eval's
K0 diag(1,-1,1) d' is exactly the view's VP v_j whatever K0's rounding.
"""
import argparse
import json
import os
import sys

import numpy as np


def read_camera(path):
    rows = [list(map(float, l.split())) for l in open(path) if l.strip()]
    K = np.array(rows[0:3])
    R = np.array(rows[4:7])
    C = np.array(rows[7])
    wh = rows[8]
    return K, R, C, wh


def cmd_resize(a):
    import cv2  # python3-opencv: only resize and draw need it
    os.makedirs(os.path.join(a.out, "images"), exist_ok=True)
    cams = {}
    for scene in sorted(os.listdir(a.strecha)):
        idir = os.path.join(a.strecha, scene, "images")
        cdir = os.path.join(a.strecha, scene, "gt_dense_cameras")
        if not os.path.isdir(idir) or not os.path.isdir(cdir):
            continue
        for name in sorted(os.listdir(idir)):
            cpath = os.path.join(cdir, name + ".camera")
            if not os.path.exists(cpath):
                continue
            img = cv2.imread(os.path.join(idir, name), cv2.IMREAD_COLOR)
            if img is None:
                sys.exit(f"strecha_vps: cannot read {os.path.join(idir, name)}")
            K, R, C, wh = read_camera(cpath)
            s = a.width / wh[0]  # camera file is for the full-resolution image
            h = int(round(wh[1] * s))
            small = cv2.resize(img, (a.width, h), interpolation=cv2.INTER_AREA)
            iid = f"{scene}_{os.path.splitext(name)[0]}"
            cv2.imwrite(os.path.join(a.out, "images", iid + ".jpg"), small, [cv2.IMWRITE_JPEG_QUALITY, 95])
            # Pixel-centre coordinates scale as x' = (x + 0.5) s - 0.5.
            Ks = np.diag([s, s, 1.0]) @ K
            Ks[0, 2] = (K[0, 2] + 0.5) * s - 0.5
            Ks[1, 2] = (K[1, 2] + 0.5) * s - 0.5
            cams[iid] = {"scene": scene, "K": Ks.tolist(), "R": R.tolist(), "size": [a.width, h]}
    json.dump(cams, open(os.path.join(a.out, "cameras.json"), "w"), indent=1)
    print(f"strecha_vps: {len(cams)} images in {a.out}/images", file=sys.stderr)


def load_lines(dirs, iid):
    segs = []
    for d in dirs:
        p = os.path.join(d, iid + ".json")
        if not os.path.exists(p):
            sys.exit(f"strecha_vps: {p} is missing (run the detector on {iid})")
        L = np.asarray(json.load(open(p))["lines"], dtype=np.float64).reshape(-1, 4)
        segs.append(L)
    return np.concatenate(segs) if segs else np.zeros((0, 4))


def homog_lines(S):
    p1 = np.c_[S[:, 0:2], np.ones(len(S))]
    p2 = np.c_[S[:, 2:4], np.ones(len(S))]
    return np.cross(p1, p2)


def residuals(S, v):
    """refine::vp_residual for every segment of S against homogeneous image point v."""
    mx, my = 0.5 * (S[:, 0] + S[:, 2]), 0.5 * (S[:, 1] + S[:, 3])
    l1 = my * v[2] - v[1]
    l2 = v[0] - mx * v[2]
    l3 = mx * v[1] - my * v[0]
    n = np.hypot(l1, l2)
    half = 0.5 * np.hypot(S[:, 2] - S[:, 0], S[:, 3] - S[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.abs(S[:, 0] * l1 + S[:, 1] * l2 + l3) / n
    return np.where(n > 0, r, half)


class View:
    def __init__(self, iid, cam, S):
        self.iid, self.K, self.R = iid, np.array(cam["K"]), np.array(cam["R"])
        self.S = S
        self.len = np.hypot(S[:, 2] - S[:, 0], S[:, 3] - S[:, 1])
        n = (self.R @ self.K.T @ homog_lines(S).T).T  # interpretation-plane normals, world frame
        self.n = n / np.linalg.norm(n, axis=1, keepdims=True)
        self.free = np.ones(len(S), dtype=bool)

    def vp(self, d):
        return self.K @ self.R.T @ d

    def support(self, d, thr):
        return residuals(self.S, self.vp(d)) < thr


def fit_direction(views, masks):
    M = np.zeros((3, 3))
    for v, m in zip(views, masks):
        w = v.len[m] ** 2  # a longer segment's normal is better determined
        M += (v.n[m] * w[:, None]).T @ v.n[m]
    return np.linalg.eigh(M)[1][:, 0]


def score(views, d, thr):
    masks = [v.support(d, thr) & v.free for v in views]
    return sum(v.len[m].sum() for v, m in zip(views, masks)), masks


def fit_scene(views, a, rng):
    dirs = []
    first = None
    for _ in range(a.max_dirs):
        best, best_d = 0.0, None
        cand = [v for v in views if v.free.sum() >= 2]
        if not cand:
            break
        for _ in range(a.iterations):
            v = cand[rng.integers(len(cand))]
            idx = np.flatnonzero(v.free & (v.len > 15))
            if len(idx) < 2:
                continue
            i, j = rng.choice(idx, 2, replace=False)
            x = np.cross(homog_lines(v.S[[i]])[0], homog_lines(v.S[[j]])[0])
            d = v.R @ np.linalg.solve(v.K, x)
            if not np.linalg.norm(d) > 0:
                continue
            d /= np.linalg.norm(d)
            s, _ = score(views, d, a.threshold)
            if s > best:
                best, best_d = s, d
        if best_d is None:
            break
        d = best_d
        # Refit on the supporting segments and re-select them, to a fixed point. Not "while the
        # support grows": near the direction the support is flat (a 20 px segment supports any
        # direction within 5.7 deg), and a stop on it left synthetic directions 1 deg off.
        for _ in range(20):
            _, masks = score(views, d, a.threshold)
            nd = fit_direction(views, masks)
            nd *= np.sign(nd @ d) or 1.0
            moved = np.arccos(min(1.0, abs(nd @ d)))
            d = nd
            if moved < 1e-9:
                break
        s, masks = score(views, d, a.threshold)
        if first is None:
            first = s
        if s < a.min_share * first:
            break
        for v, m in zip(views, masks):
            v.free &= ~m
        # A direction close to a stronger one collects the stronger one's imprecise segments
        # (a halo just outside the threshold), not a structure of its own.
        if all(np.degrees(np.arccos(min(1.0, abs(d @ q)))) >= a.min_angle for q, _ in dirs):
            dirs.append((d, s))
    return dirs


def cmd_fit(a):
    cams = json.load(open(os.path.join(a.out, "cameras.json")))
    rng = np.random.default_rng(a.seed)
    os.makedirs(os.path.join(a.out, "gt"), exist_ok=True)
    scenes = sorted({c["scene"] for c in cams.values()})
    report = {}
    K0 = None
    for scene in scenes:
        ids = sorted(i for i, c in cams.items() if c["scene"] == scene)
        views = [View(i, cams[i], load_lines(a.lines, i)) for i in ids]
        dirs = fit_scene(views, a, rng)
        for v in views:
            v.free[:] = True
        angles = [[float(np.degrees(np.arccos(min(1.0, abs(p[0] @ q[0]))))) for q in dirs] for p in dirs]
        rep = {"directions": [d.tolist() for d, _ in dirs], "support_px": [float(s) for _, s in dirs],
               "angles_deg": angles, "views": {}}
        for v in views:
            K = v.K
            if K0 is None:
                K0 = K.copy()
            cols, lines, info = [], [], []
            for k, (d, _) in enumerate(dirs):
                m = v.support(d, a.threshold)
                if m.sum() < a.min_support:
                    info.append(int(m.sum()))
                    continue
                vp = v.vp(d)
                dd = np.diag([1.0, -1.0, 1.0]) @ np.linalg.solve(K0, vp)
                cols.append(dd / np.linalg.norm(dd))
                info.append(int(m.sum()))
                for s in v.S[m]:
                    lines.append((s, len(cols)))
            rep["views"][v.iid] = info
            with open(os.path.join(a.out, "gt", v.iid + "_GroundTruthVP_CamParams.txt"), "w") as f:
                f.write(f"# {len(cols)} directions of scene {scene} (bench/vpdev/strecha_vps.py)\n")
                if cols:
                    Dm = np.array(cols).T
                    for r in range(3):
                        f.write(" ".join(f"{x:.12g}" for x in Dm[r]) + "\n")
            # The pooled detectors' supporting segments, 1-based as York Urban's files: the
            # consistency table on this set measures agreement with them, not with a hand labelling.
            with open(os.path.join(a.out, "gt", v.iid + "_lines.txt"), "w") as f:
                for s, lab in lines:
                    f.write(" ".join(f"{x + 1:.4f}" for x in s) + f" {min(lab, 3) if lab <= 3 else 0}\n")
        report[scene] = rep
        print(f"{scene}: {len(dirs)} directions, support " +
              ", ".join(f"{s:.0f}" for _, s in dirs) + " px; angles " +
              "; ".join(" ".join(f"{x:5.1f}" for x in row) for row in angles), file=sys.stderr)
    with open(os.path.join(a.out, "camera.txt"), "w") as f:
        f.write("# Strecha VP development set (bench/vpdev/strecha_vps.py); pp 1-based as York Urban\n")
        f.write(f"focal_px {K0[0, 0]:.6f}\npp_x {K0[0, 2] + 1:.6f}\npp_y {K0[1, 2] + 1:.6f}\n")
    json.dump(report, open(os.path.join(a.out, "directions.json"), "w"), indent=1)


def cmd_draw(a):
    """The view's segments coloured by the ground-truth direction they support (grey: none)."""
    import cv2
    cams = json.load(open(os.path.join(a.out, "cameras.json")))
    rep = json.load(open(os.path.join(a.out, "directions.json")))
    if a.id not in cams:
        sys.exit(f"strecha_vps: no image '{a.id}' in {a.out}/cameras.json")
    v = View(a.id, cams[a.id], load_lines(a.lines, a.id))
    img = cv2.imread(os.path.join(a.out, "images", a.id + ".jpg"), cv2.IMREAD_GRAYSCALE)
    canvas = cv2.cvtColor(img // 2 + 64, cv2.COLOR_GRAY2BGR)
    colours = [(0, 0, 255), (0, 200, 0), (255, 80, 0), (0, 220, 255), (255, 0, 255), (255, 255, 0)]
    label = np.full(len(v.S), -1)
    best = np.full(len(v.S), a.threshold)
    for k, d in enumerate(rep[cams[a.id]["scene"]]["directions"]):
        r = residuals(v.S, v.vp(np.array(d)))
        better = r < best
        label[better], best[better] = k, r[better]
    for s, k in zip(v.S, label):
        c = (160, 160, 160) if k < 0 else colours[k % len(colours)]
        p1 = tuple(int(round(x * 4)) for x in s[0:2]); p2 = tuple(int(round(x * 4)) for x in s[2:4])
        cv2.line(canvas, p1, p2, c, 1 if k < 0 else 2, cv2.LINE_AA, shift=2)
    if os.path.exists(a.output) and not a.overwrite:
        sys.exit(f"strecha_vps: {a.output} exists (--overwrite replaces it)")
    cv2.imwrite(a.output, canvas)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("resize")
    r.add_argument("strecha")
    r.add_argument("out")
    r.add_argument("--width", type=int, default=768)
    f = sub.add_parser("fit")
    f.add_argument("out")
    f.add_argument("lines", nargs="+")
    f.add_argument("--threshold", type=float, default=1.0, help="support: d_VP below this (px)")
    f.add_argument("--min-support", type=int, default=8, help="segments a view needs to keep a direction")
    f.add_argument("--min-share", type=float, default=0.05, help="stop below this share of the first's support")
    f.add_argument("--max-dirs", type=int, default=6)
    f.add_argument("--min-angle", type=float, default=15, help="drop a direction this close (deg) to a stronger one")
    f.add_argument("--iterations", type=int, default=3000)
    f.add_argument("--seed", type=int, default=0)
    g = sub.add_parser("draw")
    g.add_argument("out")
    g.add_argument("id")
    g.add_argument("lines", nargs="+")
    g.add_argument("-o", "--output", required=True)
    g.add_argument("--threshold", type=float, default=1.0)
    g.add_argument("--overwrite", action="store_true")
    a = p.parse_args()
    {"resize": cmd_resize, "fit": cmd_fit, "draw": cmd_draw}[a.cmd](a)


if __name__ == "__main__":
    main()
