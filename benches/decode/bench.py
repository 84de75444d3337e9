#!/usr/bin/env python3
"""Decode benchmark: fruitcloud (library and CLI) side by side with velodyne_decoder 3.1.0.

For each capture, in one run and interleaved (round-robin, so machine load hits all three alike):
- velodyne_decoder: `velodyne_decoder.read_pcap(path, Config(model=...))` in this process,
  counting the points of every scan (its arrays are built; nothing else is done with them);
- fruitcloud library: the `decode_bench` example (pcap_velodyne::Scans::open_columns, one scan
  of columns at a time), its own timing;
- fruitcloud CLI: `fruitcloud decode FILE --json` (streamed, no output file), timed from here.
Each reports wall seconds and CPU seconds (process_time / the thread's schedstat / the child's
rusage): on a shared machine CPU time is the steadier of the two. Medians of RUNS runs, points/s
and the ratio to velodyne_decoder. Then the peak RSS of `fruitcloud decode` streaming each file
(GNU time's max RSS). Writes a Markdown table to --out.
"""
import argparse, json, os, platform, resource, statistics, subprocess, sys, time

import velodyne_decoder as vd


def vd_run(path, model):
    cfg = vd.Config(model=getattr(vd.Model, model))
    w0, c0 = time.perf_counter(), time.process_time()
    n = scans = 0
    for _stamp, pts in vd.read_pcap(path, cfg):
        n += len(pts)
        scans += 1
    return n, scans, time.perf_counter() - w0, time.process_time() - c0


def lib_run(example, path):
    out = subprocess.run([example, path, "1", "columns"], check=True, capture_output=True, text=True)
    d = json.loads(out.stdout)
    return d["points"], d["frames"], d["runs_s"][0], d["cpu_s"][0]


def child(cmd):
    """Runs cmd; returns (stdout, wall s, CPU s, peak RSS bytes) of that child alone."""
    # wait4's ru_maxrss also counts the pages the forked Python held before exec: take the peak
    # from GNU time (%M = max RSS in KiB) when /usr/bin/time is there.
    gnu_time = os.path.exists("/usr/bin/time")
    full = ["/usr/bin/time", "-f", "%M"] + cmd if gnu_time else cmd
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    p = subprocess.run(full, capture_output=True)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"{cmd} exited {p.returncode}: {p.stderr.decode(errors='replace')}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rss = int(p.stderr.split()[-1]) * 1024 if gnu_time else after.ru_maxrss * 1024
    return p.stdout, wall, cpu, rss


def cli_run(fruitcloud, path):
    out, wall, cpu, rss = child([fruitcloud, "decode", path, "--json"])
    s = json.loads(out)
    return s["points"], s["frames"], wall, cpu, rss


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fruitcloud", required=True)
    ap.add_argument("--example", required=True, help="the decode_bench example binary")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", required=True)
    ap.add_argument("--cli-rss-only", action="store_true",
                    help="time only velodyne_decoder and the library; use the CLI for peak RSS (e.g. a debug build)")
    ap.add_argument("--rss-file", action="append", default=[],
                    help="LABEL=PATH: an extra capture measured for peak RSS only (e.g. the 1 GB one)")
    ap.add_argument("files", nargs="+", help="LABEL=PATH=MODEL (MODEL as velodyne_decoder names it)")
    a = ap.parse_args()
    rows, rss_rows = [], []
    for spec in a.files:
        label, path, model = spec.split("=")
        size = os.path.getsize(path)
        res = {"vd": [], "lib": []} if a.cli_rss_only else {"vd": [], "lib": [], "cli": []}
        counts = {}
        for r in range(a.runs):
            n, f, w, c = vd_run(path, model)
            res["vd"].append((w, c)); counts["vd"] = (n, f)
            n, f, w, c = lib_run(a.example, path)
            res["lib"].append((w, c)); counts["lib"] = (n, f)
            if "cli" in res:
                n, f, w, c, _ = cli_run(a.fruitcloud, path)
                res["cli"].append((w, c)); counts["cli"] = (n, f)
            print(f"{label} run {r + 1}/{a.runs}: " + ", ".join(
                f"{k} {v[-1][0]:.3f} s wall {v[-1][1]:.3f} s cpu" for k, v in res.items()), file=sys.stderr)
        med = {k: (statistics.median(x[0] for x in v), statistics.median(x[1] for x in v)) for k, v in res.items()}
        for k, name in [("vd", "velodyne_decoder.read_pcap"), ("lib", "fruitcloud library (Scans::open_columns)"),
                        ("cli", "fruitcloud decode --json")]:
            if k not in res:
                continue
            n, f = counts[k]
            w, c = med[k]
            rows.append((label, size, name, n, f, w, c, n / w, n / c,
                         med["vd"][0] / w, med["vd"][1] / c))
        n, _, _, _, rss = cli_run(a.fruitcloud, path)
        rss_rows.append((label, size, n, rss))
    for spec in a.rss_file:
        label, path = spec.split("=")
        n, _, _, _, rss = cli_run(a.fruitcloud, path)
        rss_rows.append((label, os.path.getsize(path), n, rss))
    py = f"Python {platform.python_version()}, velodyne_decoder {vd.__version__}"
    with open(a.out, "w") as fh:
        fh.write(f"# Decode benchmark, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}\n\n")
        fh.write(f"Machine: {os.cpu_count()} cores, load average at the end {os.getloadavg()[0]:.1f}; {py}.\n")
        fh.write(f"Median of {a.runs} interleaved runs; all single-threaded. Ratio = velodyne_decoder time / ours.\n\n")
        fh.write("| capture | MB | decoder | points | frames | wall s | CPU s | Mpts/s wall | Mpts/s CPU | ratio wall | ratio CPU |\n")
        fh.write("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n")
        for (label, size, name, n, f, w, c, pw, pc, rw, rc) in rows:
            fh.write(f"| {label} | {size / 1e6:.1f} | {name} | {n} | {f} | {w:.3f} | {c:.3f} | "
                     f"{pw / 1e6:.2f} | {pc / 1e6:.2f} | {rw:.2f}× | {rc:.2f}× |\n")
        fh.write("\nPeak resident memory of `fruitcloud decode FILE --json` (streaming, wait4 rusage):\n\n")
        fh.write(f"CLI binary: {a.fruitcloud}\n\n")
        fh.write("| capture | MB | points | peak RSS MB |\n|---|---:|---:|---:|\n")
        for (label, size, n, rss) in rss_rows:
            fh.write(f"| {label} | {size / 1e6:.1f} | {n} | {rss / 1e6:.1f} |\n")
    print(open(a.out).read())


if __name__ == "__main__":
    main()
