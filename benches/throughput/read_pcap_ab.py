"""read_pcap before / after / velodyne_decoder in one long-running process, interleaved (issue 21).

    python read_pcap_ab.py PCAP REPEAT AFTER_NATIVE.so BEFORE_NATIVE.so

Loads two builds of the wheel's native module side by side (each as its own `_native`), checks
that they return the same arrays, then times `read_pcap`'s work (decode_capture + the dict and
summary of `fruitcloud.read_pcap`) of each and velodyne_decoder's decode of every scan
(concatenated), round-robin; prints one JSON line of medians [ms]. Fresh arrays every call: their
page faults count, as a user's would.
"""

import importlib.util
import json
import sys
import time

import numpy as np


def native(name, path):
    spec = importlib.util.spec_from_file_location(f"{name}._native", path)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def main():
    pcap, repeat, after_so, before_so = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    import velodyne_decoder as vd

    mods = {"after": native("fc_after", after_so), "before": native("fc_before", before_so)}
    cfg = vd.Config(model=vd.Model.VLP16)
    overrides = json.dumps({"vertical_correction": True})

    def read(m):
        cols, summary = m.decode_capture(pcap, overrides)
        cols = dict(cols)
        cols["summary"] = json.loads(summary)
        return cols

    def vdd():
        return np.concatenate([pts for _, pts in vd.read_pcap(pcap, cfg)])

    a, b = read(mods["after"]), read(mods["before"])
    assert a.keys() == b.keys()
    for k in a:
        if k != "summary":
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
            assert a[k].flags["C_CONTIGUOUS"], k
    assert a["summary"] == b["summary"]
    fns = {"after": lambda: read(mods["after"]), "before": lambda: read(mods["before"]),
           "velodyne_decoder": vdd}
    times = {k: [] for k in fns}
    for f in fns.values():
        f()  # warm-up
    for _ in range(repeat):
        for k, f in fns.items():
            t = time.perf_counter()
            r = f()
            times[k].append((time.perf_counter() - t) * 1e3)
            del r
    med = {k: float(np.median(v)) for k, v in times.items()}
    med["points"] = int(len(a["x"]))
    print(json.dumps(med))


if __name__ == "__main__":
    main()
