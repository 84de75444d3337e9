"""One side-by-side measurement in a fresh process: load the input (untimed), run one
implementation REPEAT times, print one JSON line with every time, the median, and the process's
resident memory (after loading, and at its peak).

    stage.py TASK IMPL INPUT [--repeat N] [--eps E --min-samples M --k K --alpha A]

TASK/IMPL:
    decode  fruitcloud | velodyne_decoder        INPUT = a Velodyne pcap
    sor     fruitcloud | open3d | sklearn        INPUT = .npy (n, 3) float32 points
    dbscan  fruitcloud | open3d | sklearn        INPUT = .npy (n, 3) float32 points

Every implementation gets the same points and parameters; each one's own threading is left at
its default on this machine (Rayon: every core; scikit-learn: n_jobs=-1; Open3D: OpenMP, every
core). Peaks are the whole process's (`ru_maxrss`): the interpreter, the imported libraries and
the input count in both columns, so compare the peak minus the loaded figure.
"""

import argparse
import json
import resource
import sys
import time

import numpy as np


def rss_kb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def current_rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def decode_fruitcloud(path, a):
    import fruitcloud

    def run():
        pts = fruitcloud.read_pcap(path)
        return {"points": int(len(pts["x"])), "frames": int(pts["summary"].get("frames", 0) or 0)}

    return run, {"version": fruitcloud.version()}


def decode_velodyne_decoder(path, a):
    import velodyne_decoder as vd

    cfg = vd.Config(model=vd.Model.VLP16)

    def run():
        # The whole capture as one array, as read_pcap returns it.
        scans = [pts for _, pts in vd.read_pcap(path, cfg)]
        pts = np.concatenate(scans) if scans else np.zeros((0, 8), np.float32)
        return {"points": int(len(pts)), "frames": len(scans)}

    return run, {"version": vd.__version__}


def load_points(path):
    pts = np.load(path)
    if pts.ndim != 2 or pts.shape[1] != 3:
        sys.exit(f"{path}: expected an (n, 3) array, got {pts.shape}")
    return np.ascontiguousarray(pts, dtype=np.float32)


def sor_fruitcloud(pts, a):
    import fruitcloud

    return (lambda: {"kept": int(fruitcloud.statistical_outlier_removal(pts, k=a.k, alpha=a.alpha).sum())},
            {"version": fruitcloud.version()})


def sor_open3d(pts, a):
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))

    def run():
        # Open3D: mean distance to nb_neighbors neighbours (itself excluded), keep ≤ μ + std_ratio·σ.
        _, idx = pc.remove_statistical_outlier(nb_neighbors=a.k, std_ratio=max(a.alpha, 1e-12))
        return {"kept": int(len(idx))}

    return run, {"version": o3d.__version__}


def sor_sklearn(pts, a):
    import sklearn
    from sklearn.neighbors import NearestNeighbors

    p64 = pts.astype(np.float64)

    def run():
        nn = NearestNeighbors(n_neighbors=a.k + 1, algorithm="kd_tree", n_jobs=-1).fit(p64)
        d, _ = nn.kneighbors(p64)
        m = d[:, 1:].mean(axis=1)
        return {"kept": int((m <= m.mean() + a.alpha * m.std(ddof=1)).sum())}

    return run, {"version": sklearn.__version__}


def _clusters(labels):
    labels = np.asarray(labels)
    return {"clusters": int(labels.max() + 1) if len(labels) else 0, "noise": int((labels < 0).sum())}


def dbscan_fruitcloud(pts, a):
    import fruitcloud

    return (lambda: _clusters(fruitcloud.dbscan(pts, eps=a.eps, min_samples=a.min_samples)),
            {"version": fruitcloud.version()})


def dbscan_open3d(pts, a):
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
    # Open3D's min_points counts the point itself, as scikit-learn's min_samples does.
    return (lambda: _clusters(pc.cluster_dbscan(eps=a.eps, min_points=a.min_samples, print_progress=False)),
            {"version": o3d.__version__})


def dbscan_sklearn(pts, a):
    import sklearn
    from sklearn.cluster import DBSCAN

    p64 = pts.astype(np.float64)
    return (lambda: _clusters(DBSCAN(eps=a.eps, min_samples=a.min_samples, algorithm="kd_tree", n_jobs=-1).fit(p64).labels_),
            {"version": sklearn.__version__})


TASKS = {
    ("decode", "fruitcloud"): (str, decode_fruitcloud),
    ("decode", "velodyne_decoder"): (str, decode_velodyne_decoder),
    ("sor", "fruitcloud"): (load_points, sor_fruitcloud),
    ("sor", "open3d"): (load_points, sor_open3d),
    ("sor", "sklearn"): (load_points, sor_sklearn),
    ("dbscan", "fruitcloud"): (load_points, dbscan_fruitcloud),
    ("dbscan", "open3d"): (load_points, dbscan_open3d),
    ("dbscan", "sklearn"): (load_points, dbscan_sklearn),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("task")
    ap.add_argument("impl")
    ap.add_argument("input")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--eps", type=float, default=0.03)
    ap.add_argument("--min-samples", type=int, default=16)
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--alpha", type=float, default=0.0)
    a = ap.parse_args()
    if (a.task, a.impl) not in TASKS:
        sys.exit(f"unknown task/impl {a.task}/{a.impl}; known: {sorted(TASKS)}")
    load, make = TASKS[(a.task, a.impl)]
    data = load(a.input)
    run, info = make(data, a)
    loaded = current_rss_kb()
    times, result = [], None
    for _ in range(a.repeat):
        t = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t)
    out = {"task": a.task, "impl": a.impl, "input": a.input, "repeat": a.repeat, "times_s": times,
           "median_s": float(np.median(times)), "rss_loaded_kb": loaded, "rss_peak_kb": rss_kb(),
           "result": result, **info}
    if a.task != "decode":
        out["n"] = int(len(data))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
