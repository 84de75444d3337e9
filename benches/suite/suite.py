"""The side-by-side benchmark suite (issue 10): fruitcloud and its peers on the same inputs in one
run, medians of REPEAT runs, ratios, peak resident memory, the machine, and a 4-size scaling table
per stage. Writes BENCHMARKS.md (and the raw numbers as JSON beside the work directory).

Run it through `benches/suite/run.sh`, which installs the peers and builds fruitcloud first:

    python benches/suite/suite.py --bin target/release/fruitcloud --examples target/release/examples \
        --work /tmp/fruitcloud-bench --out BENCHMARKS.md [--quick] [--repeat 5] [--stages decode,sor,...]

Stages (each a table; sizes grow by ×2):
  decode     Velodyne pcap → points: `fruitcloud.read_pcap` vs `velodyne_decoder.read_pcap` (same
             process kind, whole capture to arrays); the real GRAP capture + 4 simulated passes.
  sor        statistical outlier removal (k 20, α 0) on the georeferenced cloud of a simulated
             row: fruitcloud vs Open3D vs scikit-learn (kd-tree kNN).
  dbscan     DBSCAN (ε 3 cm, min_samples 16) unfiltered (the raw georeferenced cloud) and
             filtered (after the reflectance threshold and SOR, the pipeline's input): fruitcloud
             vs scikit-learn vs Open3D.
  pipeline   the whole LiDAR pipeline on simulated rows (`fruitcloud georef` both passes →
             `fruitcloud detect --gt`), per stage; and decode + georeference of the real capture
             vs the numpy re-implementation of the authors' procedure (benches/georef/mtls_reference.py).
  project    P7 multi-view projection on generated photo sets (crates/project's bench scene):
             `fruitcloud project` and the Rust bench runner vs benches/project/numpy_project.py.
"""

import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
STAGE = os.path.join(HERE, "stage.py")
REAL_PCAP = "real/GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap"
REAL_GNSS = "real/GNSS_Track_data_sample.txt"


# The highest 1-minute load average seen at any log line of this run (the benchmark itself adds
# up to one per core).
LOAD_MAX = [0.0]


def log(*a):
    LOAD_MAX[0] = max(LOAD_MAX[0], os.getloadavg()[0])
    print(time.strftime("%H:%M:%S"), *a, file=sys.stderr, flush=True)


TIME = shutil.which("time", path="/usr/bin:/bin") or "/usr/bin/time"


def run_measured(args, cwd=None, env=None):
    """Runs a command; returns (wall seconds, peak RSS kB of that process, stdout, stderr).

    The peak comes from GNU time (`%M`): a child spawned straight from this (large) Python
    process would carry this process's resident size into its own `ru_maxrss` at exec."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err, \
            tempfile.NamedTemporaryFile("r", suffix=".rss") as rss:
        t = time.perf_counter()
        p = subprocess.run([TIME, "-f", "%M", "-o", rss.name, *map(str, args)], stdout=out, stderr=err,
                           cwd=cwd, env=env)
        wall = time.perf_counter() - t
        out.seek(0)
        err.seek(0)
        o, e = out.read().decode(errors="replace"), err.read().decode(errors="replace")
        lines = [x for x in rss.read().split() if x.isdigit()]
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, args))} exited {p.returncode}:\n{e[-3000:]}")
    return wall, int(lines[-1]) if lines else 0, o, e


class Suite:
    def __init__(self, a):
        self.a = a
        self.py = a.python
        self.bin = a.bin
        self.work = a.work
        os.makedirs(self.work, exist_ok=True)
        self.results = {"started_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                        "machine": machine(), "stages": {}, "quick": a.quick, "repeat": a.repeat}

    # ---- measurement helpers -------------------------------------------------------------
    def cached(self, key, fn):
        """Each measured cell is kept in WORK/cells/, so a run that was cut short resumes where
        it stopped (delete the folder, or use a new --work, to measure everything again)."""
        import hashlib

        h = hashlib.sha1(json.dumps([key, self.a.repeat]).encode()).hexdigest()[:16]
        d = os.path.join(self.work, "cells")
        os.makedirs(d, exist_ok=True)
        path = os.path.join(d, h + ".json")
        if os.path.exists(path):
            with open(path) as f:
                return json.load(f)
        r = fn()
        with open(path + ".tmp", "w") as f:
            json.dump(r, f)
        os.replace(path + ".tmp", path)
        return r

    def stage_py(self, task, impl, inp, **params):
        args = [self.py, STAGE, task, impl, inp, "--repeat", str(self.a.repeat)]
        for k, v in params.items():
            args += [f"--{k.replace('_', '-')}", str(v)]

        def measure():
            log(task, impl, os.path.basename(inp))
            _, rss, o, _ = run_measured(args)
            r = json.loads(o.strip().splitlines()[-1])
            r["rss_peak_kb"] = max(r["rss_peak_kb"], rss)
            return r

        return self.cached(args[1:], measure)

    def cmd_repeated(self, args, parse=None, cwd=None, env=None):
        """REPEAT runs of a command: wall medians, peak RSS, the last run's parsed stdout."""
        return self.cached([str(x) for x in args], lambda: self._cmd_repeated(args, parse, cwd, env))

    def _cmd_repeated(self, args, parse=None, cwd=None, env=None):
        log(*[os.path.basename(str(x)) for x in args[:3]])
        times, peak, parsed = [], 0, None
        for _ in range(self.a.repeat):
            wall, rss, o, _ = run_measured(args, cwd=cwd, env=env)
            times.append(wall)
            peak = max(peak, rss)
            parsed = parse(o) if parse else None
        return {"times_s": times, "median_s": float(np.median(times)), "rss_peak_kb": peak, "result": parsed}

    def fc(self, *args):
        return [self.bin, *map(str, args)]

    # ---- inputs ---------------------------------------------------------------------------
    def simulate(self, trees):
        d = os.path.join(self.work, f"sim_{trees}")
        if not os.path.exists(os.path.join(d, "scene.json")):
            log(f"simulate {trees} trees")
            run_measured(self.fc("simulate", "--trees", trees, "--seed", 1, "--passes", "h1-e,h1-w", "--out", d, "--json"))
        flat = os.path.join(d, "gt_flat")
        if not os.path.isdir(flat):
            os.makedirs(flat)
            ann = os.path.join(d, "gt", "annotations")
            for tree in sorted(os.listdir(ann)):
                sub = os.path.join(ann, tree)
                if os.path.isdir(sub):
                    for f in sorted(os.listdir(sub)):
                        shutil.copy(os.path.join(sub, f), os.path.join(flat, f"{tree}_{f}"))
        return d

    def georef_args(self, d, out):
        with open(os.path.join(d, "scene.json")) as f:
            zone = json.load(f)["config"]["scene"]["utm_zone"]
        args = ["georef"]
        for p in ("h1-e", "h1-w"):
            args += ["--lidar", os.path.join(d, "lidar", f"{p}.pcap")]
        for p in ("h1-e", "h1-w"):
            args += ["--gnss", os.path.join(d, "gnss", f"{p}.txt")]
        args += ["--utm-zone", f"{zone}N", "-o", out, "--json"]
        return self.fc(*args)

    def row_cloud(self, trees):
        d = self.simulate(trees)
        out = os.path.join(d, "cloud.ply")
        if not os.path.exists(out):
            log(f"georef {trees} trees")
            run_measured(self.georef_args(d, out))
        return d, out

    def cloud_inputs(self, sizes):
        """Unfiltered and filtered (reflectance + SOR) point sets of each size, cut from one
        georeferenced simulated row along the row so that the density stays the row's."""
        import fruitcloud

        need = max(sizes)
        trees = self.a.trees_for_clouds
        while True:
            d, path = self.row_cloud(trees)
            c = fruitcloud.read_cloud(path)
            if len(c["x"]) >= need or trees >= 64:
                break
            trees *= 2
        xyz = np.column_stack([c["x"], c["y"], c["z"]])
        xyz -= xyz.min(axis=0)
        along = np.argmax(np.ptp(xyz[:, :2], axis=0))
        order = np.argsort(xyz[:, along], kind="stable")
        xyz = xyz[order].astype(np.float32)
        refl = np.asarray(c["reflectance"])[order]
        thr = fruitcloud.default_config("detect")["reflectance"]
        info = {"source": path, "trees": trees, "points": int(len(xyz)), "reflectance_filter": thr}
        lo = float(thr["r_th"])
        bright = xyz[refl > lo] if thr.get("comparison") == "above" else xyz[refl >= lo]
        keep = fruitcloud.statistical_outlier_removal(bright)
        filt = np.ascontiguousarray(bright[keep])
        info.update({"reflectance_kept": int(len(bright)), "sor_kept": int(len(filt))})
        files = {"unfiltered": {}, "filtered": {}}
        for n in sizes:
            for kind, arr in (("unfiltered", xyz), ("filtered", filt)):
                m = min(n, len(arr)) if kind == "unfiltered" else int(round(len(arr) * min(1.0, n / len(xyz))))
                p = os.path.join(self.work, f"{kind}_{n}.npy")
                np.save(p, np.ascontiguousarray(arr[:m]))
                files[kind][n] = p
        return files, info

    # ---- stages ---------------------------------------------------------------------------
    def stage_decode_real(self):
        self._decode([("real GRAP capture", shared(REAL_PCAP))] if os.path.exists(shared(REAL_PCAP)) else [])

    def stage_decode_sim(self):
        self._decode([(f"simulated pass, {t} tree(s)", os.path.join(self.simulate(t), "lidar", "h1-e.pcap"))
                      for t in self.lim(self.a.decode_trees)])

    def _decode(self, inputs):
        rows = self.results["stages"].setdefault("decode", [])
        for label, path in inputs:
            row = {"input": label, "path": path, "bytes": os.path.getsize(path)}
            for impl in ("fruitcloud", "velodyne_decoder"):
                row[impl] = self.stage_py("decode", impl, path)
            row["points"] = row["fruitcloud"]["result"]["points"]
            rows.append(row)

    def _clouds(self):
        if not hasattr(self, "_cloud_files"):
            self._cloud_files, self.results["clouds"] = self.cloud_inputs(self.a.cloud_sizes)
        return self._cloud_files

    def _cloud_stage(self, key, task, kind, impls):
        files = self._clouds()
        rows = self.results["stages"].setdefault(key, [])
        for n in self.lim(self.a.cloud_sizes):
            row = {"size": n}
            for impl in impls:
                try:
                    row[impl] = self.stage_py(task, impl, files[kind][n])
                except Exception as e:  # noqa: BLE001 - a missing peer is reported, not fatal
                    row[impl] = {"error": str(e)[-500:]}
            row["n"] = row["fruitcloud"].get("n")
            rows.append(row)

    def stage_dbscan_unfiltered(self):
        self._cloud_stage("dbscan_unfiltered", "dbscan", "unfiltered", ("fruitcloud", "sklearn", "open3d"))

    def stage_dbscan_filtered(self):
        self._cloud_stage("dbscan_filtered", "dbscan", "filtered", ("fruitcloud", "sklearn", "open3d"))

    def stage_sor(self):
        self._cloud_stage("sor", "sor", "unfiltered", ("fruitcloud", "open3d", "sklearn"))

    def stage_pipeline(self):
        rows = []
        for t in self.lim(self.a.pipeline_trees):
            d = self.simulate(t)
            cloud = os.path.join(d, "bench_cloud.ply")
            geo = self.cmd_repeated(self.georef_args(d, cloud), parse=json.loads)
            dets = os.path.join(d, "bench_dets.json")
            det = self.cmd_repeated(self.fc("detect", cloud, "--gt", os.path.join(d, "gt_flat"), "-o", dets,
                                            "--no-cloud", "--json"), parse=json.loads)
            rows.append({"trees": t, "georef": geo, "detect": det})
        self.results["stages"]["pipeline"] = rows
        # Decode + georeference of the real capture vs the numpy reference procedure.
        pcap, gnss = shared(REAL_PCAP), shared(REAL_GNSS)
        if os.path.exists(pcap):
            out = os.path.join(self.work, "real_georef.ply")
            ours = self.cmd_repeated(self.fc("georef", "--lidar", pcap, "--gnss", gnss, "--preset", "grap-mtls",
                                             "-o", out, "--json"), parse=json.loads)
            ref = self.cmd_repeated([self.py, os.path.join(ROOT, "benches/georef/mtls_reference.py"), pcap, gnss,
                                     os.path.join(self.work, "ref_points.bin"), os.path.join(self.work, "ref_world.bin")],
                                    parse=lambda o: json.loads(o.strip().splitlines()[-1]))
            self.results["stages"]["georef_real"] = {"fruitcloud": ours, "reference": ref}

    def stage_project(self):
        ex = self.a.examples
        rows = []
        for photos, points in self.lim(self.a.project_sizes):
            d = os.path.join(self.work, f"proj_{photos}_{points}")
            if not os.path.exists(os.path.join(d, "cloud.npy")):
                log(f"project scene {photos} photos {points} points")
                run_measured([os.path.join(ex, "project_bench_scene"), d, str(photos), str(points)])
            row = {"photos": photos, "points": points}
            row["cli"] = self.cmd_repeated(self.fc("project", "--cameras", os.path.join(d, "sparse"), "--masks",
                                                   os.path.join(d, "masks"), "--cloud", os.path.join(d, "cloud.npy"),
                                                   "-o", os.path.join(d, "dets.json"), "--json"), parse=json.loads)
            if self.a.project_runner:
                row["rust_runner"] = self.cmd_repeated([os.path.join(ex, "project_bench_run"), d, str(photos)],
                                                       parse=json.loads)
            row["numpy"] = self.cmd_repeated([self.py, os.path.join(ROOT, "benches/project/numpy_project.py"), d,
                                              str(photos)], parse=lambda o: json.loads(o.strip().splitlines()[-1]))
            rows.append(row)
        self.results["stages"]["project"] = rows

    def save(self, t0, done):
        """Writes results.json and BENCHMARKS.md after every stage, so a run cut short still
        leaves the stages it finished."""
        self.results["load_end"] = os.getloadavg()
        self.results["load_max"] = max(LOAD_MAX[0], self.results["load_end"][0])
        self.results["seconds"] = time.time() - t0
        self.results["complete"] = done
        with open(os.path.join(self.work, "results.json"), "w") as f:
            json.dump(self.results, f, indent=1)
        write_markdown(self.results, self.a)

    def run(self):
        t0 = time.time()
        self.results["load_start"] = os.getloadavg()
        # The headline comparisons first (real-capture decode, DBSCAN up to 1.5M points),
        # so that a run cut short still has them.
        want = set(self.a.stages)
        steps = [f for name, f in (
            ("decode", self.stage_decode_real), ("dbscan", self.stage_dbscan_unfiltered),
            ("decode", self.stage_decode_sim), ("sor", self.stage_sor), ("dbscan", self.stage_dbscan_filtered),
            ("pipeline", self.stage_pipeline), ("project", self.stage_project)) if name in want]
        # Breadth first: the smallest size of every stage, then the next size of every stage...
        # (cells measured in an earlier pass are reused), so a run cut short still has every
        # stage, and its scaling rows as far as it got.
        passes = max(len(self.a.decode_trees), len(self.a.cloud_sizes), len(self.a.pipeline_trees),
                     len(self.a.project_sizes))
        for limit in range(1, passes + 1):
            self.limit = limit
            self.results["stages"] = {}
            self.results["sizes_done"] = limit
            for step in steps:
                try:
                    step()
                except Exception as e:  # noqa: BLE001 - one failing stage must not lose the others
                    log(f"{step.__name__} failed: {e}")
                    self.results.setdefault("errors", {})[step.__name__] = str(e)[-2000:]
                self.save(t0, False)
        self.save(t0, True)

    def lim(self, sizes):
        return sizes[: getattr(self, "limit", len(sizes))]


def shared(rel):
    base = os.environ.get("FRUITCLOUD_SHARED", os.path.join(ROOT, "..", "shared"))
    return os.path.join(base, "data", rel)


def machine():
    m = {"platform": platform.platform(), "python": platform.python_version(), "nproc": os.cpu_count()}
    try:
        ls = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        m["lscpu"] = {k.strip(): v.strip() for k, v in (l.split(":", 1) for l in ls.splitlines() if ":" in l)}
    except OSError:
        pass
    try:
        m["mem_total_gib"] = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError):
        pass
    try:
        m["git"] = subprocess.run(["git", "-C", ROOT, "log", "-1", "--format=%h %cI %s"], capture_output=True,
                                  text=True).stdout.strip()
    except OSError:
        pass
    vers = {}
    for mod in ("fruitcloud", "velodyne_decoder", "sklearn", "open3d", "numpy", "scipy"):
        try:
            vers[mod] = __import__(mod).__version__
            if mod == "velodyne_decoder":  # its __version__ lags its wheel's
                from importlib.metadata import version as _dist_version

                vers[mod] = f"{_dist_version('velodyne-decoder')} (module says {vers[mod]})"
        except Exception as e:  # noqa: BLE001
            vers[mod] = f"missing ({type(e).__name__})"
    m["versions"] = vers
    return m


# ---- report ------------------------------------------------------------------------------------
def fmt_s(r):
    if not r or "error" in r:
        return "failed"
    return f"{r['median_s']:.3f}"


def fmt_mb(r):
    if not r or "error" in r or "rss_peak_kb" not in r:
        return "–"
    s = f"{r['rss_peak_kb'] / 1024:.0f}"
    if "rss_loaded_kb" in r:
        s += f" (+{(r['rss_peak_kb'] - r['rss_loaded_kb']) / 1024:.0f})"
    return s


def ratio(peer, ours):
    if not peer or not ours or "error" in peer or "error" in ours or ours["median_s"] <= 0:
        return "–"
    return f"×{peer['median_s'] / ours['median_s']:.1f}"


def spread(r):
    if not r or "times_s" not in r:
        return ""
    return f"{min(r['times_s']):.3f}–{max(r['times_s']):.3f}"


def kept_sections(path):
    """The `<!-- kept: NAME -->` … `<!-- /kept: NAME -->` blocks of an existing BENCHMARKS.md,
    markers included, in file order (none when the file does not exist)."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except FileNotFoundError:
        return []
    blocks, cur, name = [], None, None
    for line in lines:
        s = line.strip()
        if cur is None and s.startswith("<!-- kept:") and s.endswith("-->"):
            name = s[len("<!-- kept:"):-3].strip()
            cur = [line]
        elif cur is not None:
            cur.append(line)
            if s == f"<!-- /kept: {name} -->":
                blocks.append(cur)
                cur = None
    if cur is not None:
        raise SystemExit(f"{path}: <!-- kept: {name} --> has no closing <!-- /kept: {name} --> line")
    return blocks


def write_markdown(res, a):
    m = res["machine"]
    ls = m.get("lscpu", {})
    L = []
    L.append("# fruitcloud benchmarks")
    L.append("")
    if not res.get("complete"):
        L.append("**Partial: the run was still going (or was cut short) when this was written.**")
        L.append("")
    L.append(f"Generated by `benches/suite/run.sh` ({'quick' if a.quick else 'full'} run) on {res['started_utc']}, "
             f"{res['seconds'] / 60:.1f} min, at `{m.get('git', '?')[:60]}`. Every number is the median of "
             f"{a.repeat} runs in this one run; fruitcloud and its peers ran one after the other on the same inputs. "
             "Ratios are peer median ÷ fruitcloud median (>1: fruitcloud faster). Peak memory is the peak resident "
             "set of the measuring process in MB; `(+N)` is its growth over the process with its libraries and "
             "input loaded, i.e. what the call itself added.")
    L.append("")
    L.append("## Machine")
    L.append("")
    L.append(f"- CPU: {ls.get('Model name', '?')}; {ls.get('CPU(s)', m.get('nproc'))} logical CPUs "
             f"({ls.get('Core(s) per socket', '?')} cores/socket × {ls.get('Socket(s)', '?')} sockets, "
             f"{ls.get('Thread(s) per core', '?')} threads/core); {m.get('mem_total_gib', '?')} GiB RAM; {m['platform']}")
    load_max = res.get("load_max")
    L.append(f"- Load average (1, 5, 15 min) at start {tuple(round(x, 1) for x in res['load_start'])}, "
             f"at end {tuple(round(x, 1) for x in res['load_end'])}"
             + (f", highest 1-min load seen during the run {load_max:.1f}." if load_max is not None else "."))
    ncpu = int(ls.get("CPU(s)") or m.get("nproc") or 1)
    if load_max is not None and load_max <= ncpu + 0.5:
        L.append(f"- **Quiet machine**: nothing else of note ran beside the benchmark (the 1-min load never "
                 f"passed {ncpu + 0.5:.1f}; the benchmark itself accounts for up to {ncpu}).")
    else:
        L.append("- **The machine was shared**: other engineers' builds and tests ran at the same time (see the "
                 "load averages), so absolute times are noisy and pessimistic; the ratios, measured back to back, "
                 "are the meaningful figures. Rerun `benches/suite/run.sh` on an idle machine for clean absolute "
                 "numbers.")
    L.append("- Threads: every implementation used its default on this machine (fruitcloud: Rayon, all cores; "
             "scikit-learn `n_jobs=-1`; Open3D OpenMP; velodyne_decoder single-threaded C++).")
    L.append("- Versions: " + ", ".join(f"{k} {v}" for k, v in m["versions"].items()) + f"; Python {m['python']}.")
    L.append("")
    st = res["stages"]
    if "decode" in st:
        L.append("## Velodyne decode: pcap → point arrays")
        L.append("")
        L.append("`fruitcloud.read_pcap(path)` (all `fruitcloud decode` columns as numpy arrays) vs "
                 "`velodyne_decoder.read_pcap(path, Config(model=VLP16))` with its scans concatenated into one "
                 "array, both from Python in a fresh process (`benches/suite/stage.py decode`).")
        L.append("")
        L.append("| input | MB | points | fruitcloud s | velodyne_decoder s | ratio | fruitcloud Mpts/s | peak MB fruitcloud | peak MB velodyne_decoder |")
        L.append("|---|---|---|---|---|---|---|---|---|")
        for r in st["decode"]:
            f, v = r["fruitcloud"], r["velodyne_decoder"]
            L.append(f"| {r['input']} | {r['bytes'] / 1e6:.1f} | {r['points']:,} | {fmt_s(f)} | {fmt_s(v)} | "
                     f"{ratio(v, f)} | {r['points'] / f['median_s'] / 1e6:.1f} | {fmt_mb(f)} | {fmt_mb(v)} |")
        L.append("")
    if "clouds" in res:
        c = res["clouds"]
        L.append("## Cloud stages: inputs")
        L.append("")
        L.append(f"Cut from `{os.path.relpath(c['source'], a.work)}` (a {c['trees']}-tree simulated row, "
                 f"`fruitcloud simulate` → `fruitcloud georef`, both passes: {c['points']:,} points; "
                 f"{c['reflectance_kept']:,} at reflectance ≥ threshold; {c['sor_kept']:,} after SOR) along the row, "
                 "so every size keeps the row's density. *unfiltered*: the raw georeferenced points (the SOR and "
                 "unfiltered DBSCAN input, as in `cargo bench -p cluster`); *filtered*: after the reflectance threshold "
                 "and SOR, i.e. the DBSCAN input of the detection pipeline, cut to the same share of the row. Same "
                 "float32 points (offsets from the row's minimum corner) for every implementation.")
        L.append("")
    for key, title, impls, param in (
        ("sor", "Statistical outlier removal (k = 20, α = 0) on unfiltered points", ("open3d", "sklearn"),
         "Open3D `remove_statistical_outlier(20, std_ratio≈0)`; scikit-learn: `NearestNeighbors(kd_tree, n_jobs=-1)` "
         "k+1 neighbours, mean distance, μ + ασ"),
        ("dbscan_unfiltered", "DBSCAN (ε = 3 cm, min_samples = 16) on unfiltered points", ("sklearn", "open3d"),
         "scikit-learn `DBSCAN(algorithm='kd_tree', n_jobs=-1)`; Open3D `cluster_dbscan` (min_points counts the point "
         "itself, as min_samples does)"),
        ("dbscan_filtered", "DBSCAN (ε = 3 cm, min_samples = 16) on filtered points (threshold + SOR)",
         ("sklearn", "open3d"), "as above"),
    ):
        if key not in st:
            continue
        L.append(f"## {title}")
        L.append("")
        L.append(f"Peers: {param}.")
        L.append("")
        head = "| points | fruitcloud s | " + " | ".join(f"{p} s | ratio" for p in impls) + \
               " | fruitcloud result | " + " | ".join(f"{p} result" for p in impls) + \
               " | peak MB fruitcloud | " + " | ".join(f"peak MB {p}" for p in impls) + " |"
        L.append(head)
        L.append("|" + "---|" * (head.count("|") - 1))
        for r in st[key]:
            f = r["fruitcloud"]
            cells = [f"{r.get('n') or r['size']:,}", fmt_s(f)]
            for p in impls:
                cells += [fmt_s(r.get(p)), ratio(r.get(p), f)]
            res_str = lambda x: ("failed" if not x or "error" in x else ", ".join(f"{k} {v:,}" for k, v in x["result"].items()))  # noqa: E731
            cells.append(res_str(f))
            cells += [res_str(r.get(p)) for p in impls]
            cells.append(fmt_mb(f))
            cells += [fmt_mb(r.get(p)) for p in impls]
            L.append("| " + " | ".join(cells) + " |")
        L.append("")
    if "pipeline" in st:
        L.append("## The whole LiDAR pipeline (simulated rows)")
        L.append("")
        L.append("`fruitcloud simulate --trees T --passes h1-e,h1-w` (untimed) → `fruitcloud georef` (decode both "
                 "pcaps, date the points on the sensor clock, georeference each with its GNSS track, merge) → "
                 "`fruitcloud detect --gt` (reflectance, SOR, DBSCAN, features, splitting, false-positive removal, "
                 "evaluation). Whole-process wall times including file reading and writing. No peer implements "
                 "the whole chain; the stage tables above and below compare the parts that have one.")
        L.append("")
        L.append("| trees | points | georef s | detect s | total s | detections | F1 | peak MB georef | peak MB detect | detect stages (s) |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for r in st["pipeline"]:
            g, d = r["georef"], r["detect"]
            gs = g["result"] or {}
            ds = d["result"] or {}
            pts = gs.get("output_points", "?")
            stages = ds.get("summary", {}).get("stages", []) if isinstance(ds.get("summary"), dict) else []
            stage_s = ", ".join(f"{s['stage']} {s['seconds']:.2f}" for s in stages)
            f1 = (ds.get("metrics") or {}).get("f1")
            L.append(f"| {r['trees']} | {pts if isinstance(pts, str) else f'{pts:,}'} | {g['median_s']:.2f} | {d['median_s']:.2f} | "
                     f"{g['median_s'] + d['median_s']:.2f} | {ds.get('detections', '?')} | "
                     f"{'?' if f1 is None else f'{f1:.3f}'} | {fmt_mb(g)} | {fmt_mb(d)} | {stage_s} |")
        L.append("")
    if "georef_real" in st:
        g = st["georef_real"]
        L.append("## Decode + georeference of the real GRAP capture")
        L.append("")
        L.append("`fruitcloud georef --preset grap-mtls` (decode + georeference + write PLY) vs "
                 "`benches/georef/mtls_reference.py` (velodyne_decoder + the numpy re-implementation of the authors' "
                 "MATLAB procedure, writing its binary outputs); whole-process wall times.")
        L.append("")
        L.append("| fruitcloud s | reference s | ratio | peak MB fruitcloud | peak MB reference |")
        L.append("|---|---|---|---|---|")
        L.append(f"| {fmt_s(g['fruitcloud'])} | {fmt_s(g['reference'])} | {ratio(g['reference'], g['fruitcloud'])} | "
                 f"{fmt_mb(g['fruitcloud'])} | {fmt_mb(g['reference'])} |")
        L.append("")
    if "project" in st:
        L.append("## Multi-view projection (P7)")
        L.append("")
        L.append("Generated photo sets (`project_bench_scene`: COLMAP model, label PNG masks, NPY cloud). "
                 "`fruitcloud project` (whole process; with `--project-runner` also the Rust bench runner "
                 "`project_bench_run`) vs `benches/project/numpy_project.py` (vectorised numpy + scikit-learn + "
                 "SciPy implementation of the same algorithm; whole process, and its own timer which excludes "
                 "the interpreter start and imports). The numpy `seconds` of the last run is shown. *Before FP*: "
                 "the candidates of association and visibility; the published 6-feature false-positive SVM then "
                 "keeps a candidate only when enough photos see it, so the small sets (few photos per apple, the "
                 "cameras spread over the same 10 m row) keep few or none.")
        L.append("")
        L.append("| photos | points | fruitcloud project s | bench runner s | numpy s (own timer) | numpy s (process) | ratio numpy ÷ fruitcloud (process) | before FP fruitcloud / numpy | detections fruitcloud / numpy | peak MB fruitcloud | peak MB numpy |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in st["project"]:
            c, n = r["cli"], r["numpy"]
            rr = r.get("rust_runner")
            rs = f"{rr['median_s']:.2f}" if rr else "–"
            own = (n.get("result") or {}).get("seconds")
            L.append(f"| {r['photos']} | {r['points']:,} | {c['median_s']:.2f} | {rs} | "
                     f"{'?' if own is None else f'{own:.2f}'} | {n['median_s']:.2f} | {ratio(n, c)} | "
                     f"{((c.get('result') or {}).get('summary') or {}).get('before_fp')} / "
                     f"{(n.get('result') or {}).get('before_fp')} | "
                     f"{(c.get('result') or {}).get('detections')} / {(n.get('result') or {}).get('detections')} | "
                     f"{fmt_mb(c)} | {fmt_mb(n)} |")
        L.append("")
    if res.get("errors"):
        L.append("## Stages that failed in this run")
        L.append("")
        for k, v in res["errors"].items():
            L.append(f"- `{k}`: {v.strip().splitlines()[-1][:300] if v.strip() else '?'}")
        L.append("")
    if not res.get("complete"):
        L.append("## Not measured in this run")
        L.append("")
        L.append(f"The run measured the first {res.get('sizes_done', '?')} size(s) of each stage (breadth first) before "
                 "it was stopped; `benches/suite/run.sh` resumes from its cells in the work directory.")
        L.append("")
    # Sections written by other benchmarks (benches/throughput/run.sh, the orchard run...) sit
    # between `<!-- kept: NAME -->` and `<!-- /kept: NAME -->` lines: carried over unchanged.
    for block in kept_sections(a.out):
        L.extend(block)
        L.append("")
    L.append("## Reproduce")
    L.append("")
    L.append("```sh")
    L.append("bash benches/suite/run.sh            # full run (this file); --quick for a small smoke run")
    L.append("bash benches/throughput/run.sh --base OLD_BINARY   # the whole-commands section (#21), by hand")
    L.append("python benches/suite/stage.py dbscan sklearn POINTS.npy --repeat 5   # one cell")
    L.append("```")
    L.append("")
    L.append(f"Raw numbers (every run's time): `{os.path.join(a.work, 'results.json')}` of the run that wrote this file.")
    L.append("")
    with open(a.out, "w") as f:
        f.write("\n".join(L))
    log("wrote", a.out)


def main():
    ap = argparse.ArgumentParser(description="fruitcloud side-by-side benchmark suite")
    ap.add_argument("--bin", required=True)
    ap.add_argument("--examples", required=True)
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(), "fruitcloud-bench"))
    ap.add_argument("--out", default=os.path.join(ROOT, "BENCHMARKS.md"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--project-runner", action="store_true", help="also time crates/project's bench runner")
    ap.add_argument("--stages", default="decode,sor,dbscan,pipeline,project")
    ap.add_argument("--render", metavar="RESULTS.json",
                    help="only rewrite --out from the results.json of an earlier run")
    a = ap.parse_args()
    a.stages = a.stages.split(",")
    if a.render:
        with open(a.render) as f:
            res = json.load(f)
        a.work = os.path.dirname(os.path.abspath(a.render))
        a.quick = res.get("quick", a.quick)
        a.repeat = res.get("repeat", a.repeat)
        write_markdown(res, a)
        return
    if a.quick:
        a.decode_trees = [1, 2]
        a.cloud_sizes = [25_000, 50_000, 100_000, 200_000]
        a.trees_for_clouds = 1
        a.pipeline_trees = [1, 2]
        a.project_sizes = [(8, 20_000), (16, 40_000)]
    else:
        # One simulated tree is ~0.34M points per pass (~0.69M georeferenced from both sides).
        a.decode_trees = [1, 2, 3, 4]
        a.cloud_sizes = [187_500, 375_000, 750_000, 1_500_000]
        a.trees_for_clouds = 3
        a.pipeline_trees = [1, 2, 3, 4]
        a.project_sizes = [(8, 125_000), (16, 250_000), (32, 500_000), (64, 1_000_000)]
    Suite(a).run()


if __name__ == "__main__":
    main()
