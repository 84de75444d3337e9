#!/usr/bin/env python3
# Usage: scripts/orchard-truth-mass.py SIM_DIR RESULTS_DIR  (after `fruitcloud simulate --rows R --out SIM_DIR`
# and `fruitcloud orchard SIM_DIR/orchard.toml -o RESULTS_DIR`).
# Per-tree mass vs the simulator's truth: scene.json fruit radii -> mass with the same model
# (rho 0.86 g/cm3, k 1, fuji), against trees.csv of `fruitcloud orchard`.
import sys, json, csv, math, os
sim, res = sys.argv[1], sys.argv[2]
rows = {}
for r in csv.DictReader(open(os.path.join(res, "trees.csv"))):
    rows[(r["row"], r["name"])] = r
print("row,tree,truth_fruit,truth_kg,truth_mean_d_mm,detections,mean_d_mm,kg_detected,kg_count_corrected,gt_fruits,field")
errs_det, errs_cc = [], []
for rid in sorted(d for d in os.listdir(sim) if d.startswith("row_")):
    sc = json.load(open(os.path.join(sim, rid, "scene.json")))
    per = {}
    for f in sc["fruits"]:
        d_cm = 200 * f["radius_m"]
        per.setdefault(f["tree"], []).append((0.86 * math.pi / 6 * d_cm ** 3, d_cm * 10))
    for t in sc["trees"]:
        m = per.get(t["name"], [])
        kg = sum(x for x, _ in m) / 1000
        md = sum(d for _, d in m) / max(len(m), 1)
        r = rows.get((rid, t["name"]), {})
        print(f"{rid},{t['name']},{len(m)},{kg:.3f},{md:.1f},{r.get('detections')},{r.get('mean_diameter_mm')},{r.get('mass_kg_detected')},{r.get('mass_kg_count_corrected')},{r.get('gt_fruits')},{r.get('field_count')}")
        if r.get("mass_kg_detected"):
            errs_det.append(float(r["mass_kg_detected"]) / kg - 1)
        if r.get("mass_kg_count_corrected"):
            errs_cc.append(float(r["mass_kg_count_corrected"]) / kg - 1)
def stats(e):
    if not e: return "n/a"
    return f"mean {100*sum(e)/len(e):+.1f} %, mean |err| {100*sum(abs(x) for x in e)/len(e):.1f} %, n={len(e)}"
print("kg_detected vs truth:", stats(errs_det))
print("kg_count_corrected vs truth:", stats(errs_cc))
