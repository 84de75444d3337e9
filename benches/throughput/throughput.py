"""Whole commands side by side (issue 21): fruitcloud (after, and before when --base is given)
against the peers of peers.py, every case run as a whole process, the variants of a case
interleaved run by run; medians of --repeat runs. Called by run.sh; writes a markdown table.

    throughput.py --bin FRUITCLOUD [--base OLD_FRUITCLOUD] --work DIR --python PY --out MD
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def wall(argv, cwd):
    """Wall time and CPU time (user + system, all threads) of one whole process [s]."""
    t = time.perf_counter()
    p = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t
    if status != 0:
        sys.exit(f"failed ({status}): {' '.join(argv)}\n{err.decode()[-2000:]}")
    return dt, ru.ru_utime + ru.ru_stime


def size_mb(path):
    return os.path.getsize(path) / 1e6 if os.path.exists(path) else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--base", help="the fruitcloud binary before the change")
    ap.add_argument("--work", required=True)
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", required=True)
    ap.add_argument("--only", default="", help="comma-separated case names")
    a = ap.parse_args()
    w = a.work
    env = json.load(open(os.path.join(w, "inputs.json")))
    peers = [a.python, os.path.join(HERE, "peers.py")]
    bins = [("after", a.bin)] + ([("before", a.base)] if a.base else [])
    try:
        import open3d  # noqa: F401
        have_o3d = True
    except Exception:
        have_o3d = False

    georef_args = ["georef", "--lidar", env["pcap"], "--gnss", env["gnss"], "--utm-zone", env["zone"]]
    cases = []  # (name, output bytes path or None, [(variant, argv)], peer variant)
    cases.append(("georef pass → LAS", "pass_after.las",
                  [(v, [b] + georef_args + ["-o", f"pass_{v}.las"]) for v, b in bins]
                  + [("velodyne_decoder decode", peers + ["decode", env["pcap"]])],
                  "velodyne_decoder decode"))
    for ext in ("npy",):
        cases.append((f"decode → {ext.upper()}", f"dec_after.{ext}",
                      [(v, [b, "decode", env["pcap"], "-o", f"dec_{v}.{ext}"]) for v, b in bins], None))
    cases.append(("convert PLY → LAS", "row_after.las",
                  [(v, [b, "convert", env["row_ply"], f"row_{v}.las"]) for v, b in bins]
                  + [("numpy + laspy", peers + ["ply2las", env["row_ply"], "row_laspy.las"])],
                  "numpy + laspy"))
    cases.append(("convert LAS → LAS", "rr_after.las",
                  [(v, [b, "convert", env["row_las"], f"rr_{v}.las"]) for v, b in bins]
                  + [("laspy", peers + ["las2las", env["row_las"], "rr_laspy.las"])], "laspy"))
    for ext in ("ply", "npy"):
        cases.append((f"convert LAS → {ext.upper()}", f"c_after.{ext}",
                      [(v, [b, "convert", env["row_las"], f"c_{v}.{ext}"]) for v, b in bins], None))
    det = [(v, [b, "detect", env["row_ply"], "--gt", env["gt"], "-o", f"det_{v}.json"]) for v, b in bins]
    det += [("after --no-cloud", [a.bin, "detect", env["row_ply"], "--gt", env["gt"], "--no-cloud",
                                  "-o", "detnc_after.json"])]
    if have_o3d:
        det.append(("open3d script", peers + ["detect", env["row_ply"]]))
    cases.append(("detect (default outputs)", None, det, "open3d script" if have_o3d else None))
    if have_o3d:
        cases.append(("SOR k 20, Python, 1.5 M points", None,
                      [("fruitcloud wheel", peers + ["sor_fruitcloud", env["sor_npy"], "20", "1.0"]),
                       ("open3d", peers + ["sor", env["sor_npy"], "20", "1.0"])], "open3d"))
    only = {s for s in a.only.split(",") if s}

    rows = []
    for name, out, variants, peer in cases:
        if only and not any(o in name for o in only):
            continue
        times = {v: [] for v, _ in variants}
        cpu = {v: [] for v, _ in variants}
        for _ in range(a.repeat):
            for v, argv in variants:
                dt, c = wall(argv, w)
                times[v].append(dt)
                cpu[v].append(c)
        med = {v: statistics.median(t) for v, t in times.items()}
        mb = size_mb(os.path.join(w, out)) if out else float("nan")
        for v, _ in variants:
            t = med[v]
            ratio = f"×{med[peer] / t:.1f}" if peer and v != peer else ""
            rate = f"{mb / t:.0f}" if out and v.startswith("after") else ""
            cratio = f"×{statistics.median(cpu[peer]) / statistics.median(cpu[v]):.1f}" if peer and v != peer else ""
            rows.append((name, v, t, min(times[v]), max(times[v]), ratio, rate,
                         statistics.median(cpu[v]), cratio))
        print(f"{name}: " + ", ".join(f"{v} {med[v]:.3f} s" for v, _ in variants), flush=True)

    # read_pcap in one long-running process (interleaved with velodyne_decoder).
    rp = subprocess.run(peers + ["read_pcap", env["real_pcap"], str(max(a.repeat, 9))],
                        capture_output=True, text=True)
    read_pcap = json.loads(rp.stdout) if rp.returncode == 0 else None

    load = os.getloadavg()
    with open(a.out, "w") as f:
        f.write("# Whole commands side by side (issue 21)\n\n")
        f.write(f"Generated by `bash benches/throughput/run.sh` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
                f"median of {a.repeat} interleaved runs (min-max in brackets), wall time and CPU time (user + system, every thread) of the whole "
                f"process, inputs in the page cache, outputs on the same tmpfs ($BENCH_WORK). Load average at the end: "
                f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores (a shared, "
                f"noisy machine: other engineers compile).\n\n")
        f.write(f"Inputs: {env['describe']}\n\n")
        f.write("| case | variant | wall median [s] | [min-max] | wall ratio vs peer | output [MB/s of wall] "
                "| CPU median [s] | CPU ratio vs peer |\n|---|---|---|---|---|---|---|---|\n")
        for name, v, t, lo, hi, ratio, rate, c, cratio in rows:
            f.write(f"| {name} | {v} | {t:.3f} | [{lo:.3f}-{hi:.3f}] | {ratio} | {rate} | {c:.3f} | {cratio} |\n")
        if read_pcap:
            fc, vd = read_pcap["fruitcloud"], read_pcap["velodyne_decoder"]
            f.write(f"\n`fruitcloud.read_pcap` (installed wheel) vs velodyne_decoder, {env['real_pcap_name']}, one "
                    f"long-running process, interleaved, median of {max(a.repeat, 9)}: {fc:.1f} ms vs "
                    f"{vd:.1f} ms → ×{vd / fc:.1f}\n")
        if not have_o3d:
            f.write("\nOpen3D is not importable in this venv: the detect and SOR rows have no peer.\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
