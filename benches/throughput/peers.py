"""The peers of benches/throughput (issue 21): what a user would run instead of a fruitcloud
command, one subcommand each, run as a whole process like the fruitcloud command it faces.

    peers.py decode PCAP                 velodyne_decoder: every scan of the capture, concatenated
    peers.py ply2las IN.ply OUT.las      numpy (binary PLY) + laspy (LAS 1.2 write)
    peers.py las2las IN.las OUT.las      laspy read + write
    peers.py detect IN.ply               Open3D: read, reflectance threshold, SOR, DBSCAN
    peers.py sor NPY K ALPHA             Open3D remove_statistical_outlier, (n, 3) float32 points
    peers.py sor_fruitcloud NPY K ALPHA  the fruitcloud wheel's statistical_outlier_removal
    peers.py read_pcap PCAP REPEAT       interleaved fruitcloud.read_pcap / velodyne_decoder in one
                                         long-running process: prints one JSON line of medians [ms]
"""

import json
import sys
import time

import numpy as np

PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2", "int16": "<i2",
    "ushort": "<u2", "uint16": "<u2", "int": "<i4", "int32": "<i4", "uint": "<u4",
    "uint32": "<u4", "float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8",
}


def read_ply(path):
    """A binary little-endian PLY's vertex element as a numpy structured array."""
    with open(path, "rb") as f:
        fields, count, n_header = [], None, 0
        while True:
            line = f.readline()
            n_header += len(line)
            t = line.decode("ascii").split()
            if not t:
                continue
            if t[0] == "format" and t[1] != "binary_little_endian":
                sys.exit(f"{path}: binary_little_endian PLY expected, got {t[1]}")
            if t[0] == "element":
                if count is not None:
                    break
                count = int(t[2])
            elif t[0] == "property":
                fields.append((t[2], PLY_TYPES[t[1]]))
            elif t[0] == "end_header":
                break
    return np.fromfile(path, dtype=np.dtype(fields), count=count, offset=n_header)


def ply2las(src, dst):
    import laspy

    v = read_ply(src)
    has_time = "time" in v.dtype.names
    header = laspy.LasHeader(point_format=1 if has_time else 0, version="1.2")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.floor([v["x"][0], v["y"][0], v["z"][0]])
    las = laspy.LasData(header)
    las.x, las.y, las.z = v["x"], v["y"], v["z"]
    if "reflectance" in v.dtype.names:
        las.intensity = np.clip(np.round(v["reflectance"] * 256.0), 0, 65535).astype(np.uint16)
    if has_time:
        las.gps_time = v["time"]
    las.write(dst)


def las2las(src, dst):
    import laspy

    laspy.read(src).write(dst)


def detect(src):
    import open3d as o3d

    v = read_ply(src)
    keep = v["reflectance"] >= 60.0
    pts = np.stack([v["x"][keep], v["y"][keep], v["z"][keep]], axis=1).astype(np.float64)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pc, _ = pc.remove_statistical_outlier(nb_neighbors=20, std_ratio=1.0)
    labels = np.asarray(pc.cluster_dbscan(eps=0.02, min_points=10))
    print(json.dumps({"points": int(len(v)), "kept": int(keep.sum()),
                      "clusters": int(labels.max() + 1) if len(labels) else 0}))


def sor(npy, k, alpha):
    import open3d as o3d

    pts = np.load(npy).astype(np.float64)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    t = time.perf_counter()
    _, idx = pc.remove_statistical_outlier(nb_neighbors=int(k), std_ratio=float(alpha))
    print(json.dumps({"kept": len(idx), "kernel_s": time.perf_counter() - t}))


def sor_fruitcloud(npy, k, alpha):
    import fruitcloud

    pts = np.ascontiguousarray(np.load(npy), dtype=np.float32)
    t = time.perf_counter()
    kept = fruitcloud.statistical_outlier_removal(pts, k=int(k), alpha=float(alpha))
    print(json.dumps({"kept": int(kept.sum()), "kernel_s": time.perf_counter() - t}))


def decode(pcap):
    import velodyne_decoder as vd

    cfg = vd.Config(model=vd.Model.VLP16)
    scans = [pts for _, pts in vd.read_pcap(pcap, cfg)]
    pts = np.concatenate(scans) if scans else np.zeros((0, 8), np.float32)
    print(json.dumps({"points": int(len(pts)), "frames": len(scans)}))


def read_pcap(pcap, repeat):
    import fruitcloud
    import velodyne_decoder as vd

    cfg = vd.Config(model=vd.Model.VLP16)

    def fc():
        return len(fruitcloud.read_pcap(pcap)["x"])

    def vdd():
        scans = [pts for _, pts in vd.read_pcap(pcap, cfg)]
        return len(np.concatenate(scans))

    times = {"fruitcloud": [], "velodyne_decoder": []}
    fc(), vdd()  # warm-up: page cache, imports
    for _ in range(int(repeat)):
        for name, f in (("fruitcloud", fc), ("velodyne_decoder", vdd)):
            t = time.perf_counter()
            f()
            times[name].append((time.perf_counter() - t) * 1e3)
    print(json.dumps({k: float(np.median(v)) for k, v in times.items()}))


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    {"decode": decode, "ply2las": ply2las, "las2las": las2las, "detect": detect, "sor": sor,
     "sor_fruitcloud": sor_fruitcloud, "read_pcap": read_pcap}[cmd](*args)
