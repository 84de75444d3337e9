"""Vectorised numpy implementation of the P7 multi-view projection (the algorithm of
crates/project/src/multiview.rs, paper settings): the side-by-side peer of the Rust benchmark.

Per photo: project all points at once (numpy), look up the label image, per instance DBSCAN
(scikit-learn, eps 0.03, min_samples 11) and keep the group nearest the camera; sequential
association by IoU > 0.5 with unification, running mean scores; then drop < 10 points, split
> 4000 with K-means (2), features (scipy ConvexHull, normalised singular values), the published
6-feature SVM.

usage: numpy_project.py SCENE_DIR [N_PHOTOS]  → prints one JSON line
SCENE_DIR is either a project_bench_scene directory (cloud.npy, sparse/, masks/) or a simulator
photo set (`fruitcloud simulate --cameras [--masks-only]`: sfm/cloud.ply, cameras/colmap/,
masks/). Photos without a mask PNG are skipped (as `fruitcloud project` counts them).
"""
import json, os, sys, time
import numpy as np
from PIL import Image
from sklearn.cluster import DBSCAN, KMeans
from scipy.spatial import ConvexHull

def quat_to_r(qw, qx, qy, qz):
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz); qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    return np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                     [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                     [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])

def read_colmap(d):
    cams = {}
    for l in open(os.path.join(d, "cameras.txt")):
        if l.startswith("#") or not l.strip(): continue
        t = l.split(); cams[int(t[0])] = (t[1], int(t[2]), int(t[3]), [float(x) for x in t[4:]])
    imgs = []
    lines = open(os.path.join(d, "images.txt")).read().split("\n")
    i = 0
    while i < len(lines):
        l = lines[i].strip(); i += 1
        if not l or l.startswith("#"): continue
        t = l.split(); i += 1
        imgs.append((int(t[0]), " ".join(t[9:]), quat_to_r(*map(float, t[1:5])), np.array(list(map(float, t[5:8]))), cams[int(t[8])]))
    imgs.sort(key=lambda x: x[0])
    return imgs

def project(X, R, t, cam):
    model, w, h, p = cam
    pc = X @ R.T + t
    z = pc[:, 2]
    ok = z > 1e-12
    n = pc[:, :2] / np.where(ok, z, 1.0)[:, None]
    if model == "SIMPLE_RADIAL":
        r2 = (n * n).sum(1); d = n * (1 + p[3] * r2)[:, None]; f, cx, cy = p[0], p[1], p[2]; fy = f
    elif model in ("PINHOLE",):
        d = n; f, fy, cx, cy = p
    else:
        raise SystemExit("numpy peer handles SIMPLE_RADIAL and PINHOLE only")
    u = f * d[:, 0] + cx; v = fy * d[:, 1] + cy
    ok &= (u >= 0) & (v >= 0) & (u < w) & (v < h)
    return ok, u, v, z

def main():
    scene = sys.argv[1]; limit = int(sys.argv[2]) if len(sys.argv) > 2 else None
    t0 = time.perf_counter()
    if os.path.exists(os.path.join(scene, "cloud.npy")):
        X = np.load(os.path.join(scene, "cloud.npy"))
        X = np.ascontiguousarray(X[:, :3], dtype=np.float64) if X.ndim == 2 else np.stack([X[c] for c in ("x", "y", "z")], 1).astype(np.float64)
        sparse = os.path.join(scene, "sparse")
    else:  # the simulator's layout
        from plyfile import PlyData
        v = PlyData.read(os.path.join(scene, "sfm", "cloud.ply"))["vertex"]
        X = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("x", "y", "z")], 1)
        sparse = os.path.join(scene, "cameras", "colmap")
    imgs = read_colmap(sparse)[:limit]
    N = len(X)
    cls = np.zeros(N, np.int64); score = np.zeros(N); ndet = np.zeros(N, np.int64)
    size = [0]; views = [0]; alive = [False]
    db = DBSCAN(eps=0.03, min_samples=11)
    for _, name, R, t, cam in imgs:
        stem = os.path.splitext(os.path.basename(name))[0]
        mp = os.path.join(scene, "masks", stem + ".png")
        if not os.path.exists(mp): continue
        mask = np.asarray(Image.open(mp)).astype(np.int64)
        sc = {d["id"]: d["score"] for d in json.load(open(mp[:-4] + ".json"))["detections"]}
        ok, u, v, z = project(X, R, t, cam)
        idx = np.nonzero(ok)[0]
        lab = mask[v[idx].astype(np.int64), u[idx].astype(np.int64)]
        keep = lab > 0
        idx, lab = idx[keep], lab[keep]
        order = np.argsort(lab, kind="stable"); idx, lab = idx[order], lab[order]
        labs, starts = np.unique(lab, return_index=True)
        ends = np.append(starts[1:], len(lab))
        for l, s0, s1 in zip(labs, starts, ends):
            s = sc.get(int(l), 1.0)
            if s < 0.5: continue
            c = idx[s0:s1]
            g = db.fit_predict(X[c])
            ng = g.max() + 1
            if ng == 0: continue
            if ng > 1:
                means = np.bincount(g[g >= 0], weights=z[c][g >= 0], minlength=ng) / np.bincount(g[g >= 0], minlength=ng)
                best = int(np.argmin(means))
            else:
                best = 0
            c = c[g == best]
            n = len(c)
            old = cls[c]
            js, inter = np.unique(old[old > 0], return_counts=True)
            sz = np.array([size[j] for j in js], dtype=np.float64)
            m = js[inter / (n + sz - inter) > 0.5] if len(js) else js
            if len(m) == 0:
                size.append(0); views.append(0); alive.append(True); target = len(size) - 1
            else:
                target = int(m[0])
                for j in m[1:]:
                    j = int(j); sel = cls == j; cls[sel] = target
                    size[target] += size[j]; size[j] = 0; views[target] += views[j]; alive[j] = False
            views[target] += 1
            moved = old != target
            for j, k in zip(*np.unique(old[moved & (old > 0)], return_counts=True)):
                size[int(j)] -= int(k)
            size[target] += int(moved.sum())
            cls[c] = target
            k = ndet[c].astype(np.float64)
            score[c] = (score[c] * k + s) / (k + 1); ndet[c] += 1
    t_proj = time.perf_counter() - t0
    # Post-processing.
    ids = np.unique(cls[cls > 0])
    order = np.argsort(cls, kind="stable"); sc_sorted = cls[order]
    groups = []
    for j in ids:
        a, b = np.searchsorted(sc_sorted, j), np.searchsorted(sc_sorted, j, side="right")
        m = np.sort(order[a:b])
        if len(m) < 10: continue
        if len(m) > 4000:
            lab = KMeans(2, n_init=1, random_state=0).fit_predict(X[m])
            groups += [m[lab == 0], m[lab == 1]]
        else:
            groups.append(m)
    mu = np.array([905.313, 6.87506e-4, 0.561652, 0.997629, 8.83810, 7.57871e-7])
    sd = np.array([1165.11, 1.94048e-3, 0.789366, 5.27759e-3, 8.70504, 4.72501e-6])
    beta = np.array([3.02765, -0.035883, -0.110747, 1.35412e-4, 0.416970, -0.0454721])
    kept = 0
    for m in groups:
        P = X[m]
        try:
            V = ConvexHull(P - P.mean(0)).volume if len(m) >= 4 else 0.0
        except Exception:
            V = 0.0
        sv = np.linalg.svd(P - P.mean(0), compute_uv=False); sv = sv / sv.sum() if sv.sum() > 0 else sv
        psi = 27 * np.prod(sv[:3]) if len(sv) >= 3 else 0.0
        x = np.array([len(m), V, psi, score[m].max(), ndet[m].mean(), V / len(m)])
        if ((x - mu) / sd) @ beta + 1.395016 > 0: kept += 1
    t = time.perf_counter() - t0
    print(json.dumps({"impl": "numpy", "photos": len(imgs), "points": N, "seconds": t, "projection_seconds": t_proj,
                      "before_fp": len(groups), "detections": kept}))

if __name__ == "__main__":
    main()
