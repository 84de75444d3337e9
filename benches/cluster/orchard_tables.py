"""Helpers of benches/cluster/orchard.sh (standard library only).

  orchard_tables.py zone SCENE.json        UTM zone of the simulated scene, e.g. 31N
  orchard_tables.py boundaries SCENE.json  tree boundaries (E N per line): midpoints between
                                           consecutive trunks, and half a spacing beyond the ends
  orchard_tables.py match OUT              the tree clouds of OUT/trees in order, each with the
                                           annotation folder of the simulated tree nearest to its
                                           centre (CLOUD=…, GT=…, NAMES=… lines); also fills
                                           OUT/gt_all with links to every annotation
  orchard_tables.py tables OUT             markdown tables of the CV runs, canopy, fruit size
"""
import csv
import glob
import json
import math
import os
import statistics
import struct
import sys

THESIS = {  # P5 Table 3, H1,n,(E+W), 11-fold CV
    "P": 0.875, "R": 0.758, "F1": 0.812, "DR": 0.823,
}


def scene(path):
    with open(path) as f:
        return json.load(f)


def zone(path):
    print(f"{scene(path)['config']['scene']['utm_zone']}N")


def boundaries(path):
    trees = scene(path)["trees"]
    bases = [t["base_utm"][:2] for t in trees]
    mids = [[(a[0] + b[0]) / 2, (a[1] + b[1]) / 2] for a, b in zip(bases, bases[1:])]
    first = [bases[0][0] - (mids[0][0] - bases[0][0]), bases[0][1] - (mids[0][1] - bases[0][1])]
    last = [bases[-1][0] + (bases[-1][0] - mids[-1][0]), bases[-1][1] + (bases[-1][1] - mids[-1][1])]
    for e, n in [first] + mids + [last]:
        print(f"{e:.3f} {n:.3f}")


def las_centre(path):
    """Mean x, y of a LAS file's points (reads the header and the point records)."""
    with open(path, "rb") as f:
        head = f.read(375)
        off = struct.unpack_from("<I", head, 96)[0]
        fmt = head[104] & 0x3F
        rec = struct.unpack_from("<H", head, 105)[0]
        n = struct.unpack_from("<I", head, 107)[0]
        if n == 0 and len(head) >= 255:
            n = struct.unpack_from("<Q", head, 247)[0]
        sx, sy, _ = struct.unpack_from("<3d", head, 131)
        ox, oy, _ = struct.unpack_from("<3d", head, 155)
        f.seek(off)
        data = f.read(n * rec)
    step = max(1, n // 20000)
    xs = ys = 0.0
    m = 0
    for i in range(0, n, step):
        x, y = struct.unpack_from("<2i", data, i * rec)
        xs += x * sx + ox
        ys += y * sy + oy
        m += 1
    del fmt
    return xs / m, ys / m


def match(out):
    sc = scene(os.path.join(out, "sim", "scene.json"))
    trees = sc["trees"]
    clouds = sorted(glob.glob(os.path.join(out, "trees", "Tree*_H1_n_EW.las")))
    names = []
    for c in clouds:
        cx, cy = las_centre(c)
        t = min(trees, key=lambda t: (t["base_utm"][0] - cx) ** 2 + (t["base_utm"][1] - cy) ** 2)
        names.append(t["name"])
        print(f"CLOUD={c}")
        print(f"GT={os.path.join(out, 'sim', 'gt', 'annotations', t['name'])}")
    if len(set(names)) != len(names):
        sys.exit(f"tree clouds {clouds} map to trees {names}: not one to one")
    print("NAMES=" + ",".join(names))
    flat = os.path.join(out, "gt_all")
    os.makedirs(flat, exist_ok=True)
    for a in glob.glob(os.path.join(out, "sim", "gt", "annotations", "*", "*.txt")):
        dst = os.path.join(flat, os.path.basename(a))
        if not os.path.exists(dst):
            os.symlink(os.path.abspath(a), dst)


def load(path):
    with open(path) as f:
        return json.load(f)


def f3(v):
    return "—" if v is None else f"{v:.3f}"


def cv_row(label, r):
    m = r["metrics"]
    fm = r.get("field") or {}
    y = r.get("yield") or {}
    return (f"| {label} | {r['provenance']} | {r['totals']['detections']} | {f3(m['dr'])} | "
            f"{f3(m['recall'])} | {f3(m['precision'])} | {f3(m['f1'])} | {f3(fm.get('recall'))} | "
            f"{f3(fm.get('precision'))} | {f3(fm.get('f1'))} | {f3(m.get('success_l'))} | "
            f"{f3(m.get('fdr_l'))} | {f3(y.get('rmse'))} | {f3(y.get('r2_fit'))} | "
            f"{f3(y.get('r2_prediction'))} |")


def tables(out):
    hdr = ("| run | provenance | D | DR | R | P | F1 | R field | P field | F1 field | "
           "Success_L | FDR_L | yield RMSE | yield R² fit | yield R² LOO |\n|" + "---|" * 15)
    print("### P5 pipeline, 11-fold leave-one-tree-out CV, H1,n,(E+W)\n")
    print(hdr)
    r = load(os.path.join(out, "cv_svm_svm.json"))
    print(cv_row("fruitcloud S+SVM+FP-SVM", r))
    print(f"| thesis P5 Table 3 | H1,n,(E+W) | | {THESIS['DR']} | {THESIS['R']} | {THESIS['P']} | "
          f"{THESIS['F1']} | | | | | | 0.057 (H(1+2)) | 0.87 (H(1+2)) | |")
    print("\nPer tree (P5 run):\n\n| tree | D | annotated | field | TP | FP | MD | R | P | F1 |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    for f in r["folds"]:
        c, m = f["counts"], f["metrics"]
        print(f"| {f['tree']} | {c['detections']} | {c['annotated']} | {f.get('field_count')} | "
              f"{c['tp']} | {c['fp']} | {c['md']} | {f3(m['recall'])} | {f3(m['precision'])} | "
              f"{f3(m['f1'])} |")
    if r.get("yield"):
        y = r["yield"]
        print(f"\nYield (leave-one-out y = a·D + b): RMSE {f3(y.get('rmse'))} (relative), "
              f"mean |error| {f3(y.get('mean_abs_error'))}, R² of the fit on all trees "
              f"{f3(y.get('r2_fit'))}, R² of the leave-one-out predictions "
              f"{f3(y.get('r2_prediction'))}; predicted total {y.get('total_predicted', 0):.0f} "
              f"of {y.get('total_field', 0):.0f} counted")
    print("\n### P4 ablation (same folds; rule-based rows need no training)\n")
    print(hdr)
    for split, fp, label in [("none", "none", "S"), ("none", "thresholds", "S+FPr"),
                             ("m1", "none", "S+M1"), ("m1", "thresholds", "S+M1+FPr"),
                             ("m2", "none", "S+M2"), ("m2", "thresholds", "S+M2+FPr"),
                             ("m3", "none", "S+M3"), ("m3", "thresholds", "S+M3+FPr"),
                             ("svm", "thresholds", "S+SVM+FPr"), ("svm", "svm", "S+SVM+FP-SVM")]:
        p = os.path.join(out, f"cv_{split}_{fp}.json")
        if os.path.exists(p):
            print(cv_row(label, load(p)))
    print("\nThesis P4 (tree 3 test, S+M2+FPr): Success_L 0.875, FDR_L 0.098, "
          "R(ID) 0.824, F1 0.858.")

    cp = os.path.join(out, "canopy.json")
    if os.path.exists(cp):
        c = load(cp)
        keys = [k for k in ("mean_height_m", "mean_top_m", "max_top_m", "mean_width_m",
                            "cross_section_area_m2", "frontal_area_m2_per_m",
                            "top_area_m2_per_m", "leaf_area_m2_per_m", "row_length_m",
                            "n_slices") if k in c]
        print("\n### Canopy geometry of the row (0.1 m slices)\n")
        print("| " + " | ".join(keys) + " |\n|" + "---|" * len(keys))
        print("| " + " | ".join(f3(c[k]) if isinstance(c[k], float) else str(c[k]) for k in keys)
              + " |")

    size(out)
    dr = os.path.join(out, "detect_row.json")
    if os.path.exists(dr):
        d = load(dr)
        st = d.get("stages") or d.get("summary", {}).get("stages") or []
        if st:
            print("\n### Whole-row detect stages (paper defaults, spheres on)\n\n"
                  "| stage | in | out | s |\n|---|---|---|---|")
            for s in st:
                print(f"| {s['stage']} | {s['n_in']} | {s['n_out']} | {s['seconds']:.3f} |")


SIZE_RUNS = [  # detections CSV, label (orchard.sh writes them)
    ("detections_iso_free.csv", "isotropic, no prior (second-wave fit)"),
    ("detections_iso_prior.csv", "isotropic + diameter prior 75 ± 12 mm"),
    ("detections.csv", "along-view + prior (default)"),
]


def size_rows(det, fruits):
    rows = []
    with open(det) as f:
        for r in csv.DictReader(f):
            if not r.get("diameter_m"):
                continue
            c = [float(r["cx"]), float(r["cy"]), float(r["cz"])]
            k = int(r.get("k") or 1)
            if k != 1:
                continue
            best = min(fruits, key=lambda t: sum((a - b) ** 2 for a, b in zip(t["center_utm"], c)))
            dist = math.dist(best["center_utm"], c)
            if dist > best["radius_m"]:
                continue  # the centroid is not inside a fruit: not a single-fruit detection
            rows.append((float(r["visible_share"]), float(r["diameter_m"]), 2 * best["radius_m"]))
    return rows


def size(out):
    """Diameter error of the sphere fits against the true diameters, by visible share."""
    sc = os.path.join(out, "sim", "scene.json")
    if not os.path.exists(sc):
        return
    fruits = scene(sc)["fruits"]
    print("\n### Fruit size: sphere-fit diameter vs true diameter (single-fruit detections)\n")
    print("Detections whose centroid lies inside a simulated fruit, matched to that fruit "
          "(true diameters N(80, 8) mm).\n")
    print("| fit | visible share | n | median abs err mm | p90 abs err mm | median signed err mm |\n"
          "|---|---|---|---|---|---|")
    bins = [(0.0, 0.05), (0.05, 0.1), (0.1, 0.15), (0.15, 0.2), (0.2, 0.3), (0.3, 1.01),
            (0.0, 1.01)]
    for name, label in SIZE_RUNS:
        det = os.path.join(out, name)
        if not os.path.exists(det):
            continue
        rows = size_rows(det, fruits)
        for lo, hi in bins:
            e = [(d - t) * 1000 for v, d, t in rows if lo <= v < hi]
            if not e:
                continue
            a = sorted(abs(x) for x in e)
            p90 = a[min(len(a) - 1, int(math.ceil(0.9 * len(a))) - 1)]
            share = "all" if (lo, hi) == (0.0, 1.01) else f"{lo:.2f}–{min(hi, 1.0):.2f}"
            print(f"| {label} | {share} | {len(e)} | {statistics.median(a):.1f} | {p90:.1f} | "
                  f"{statistics.median(e):+.1f} |")


if __name__ == "__main__":
    cmd = sys.argv[1]
    {"zone": zone, "boundaries": boundaries, "match": match, "tables": tables}[cmd](sys.argv[2])
