#!/usr/bin/env bash
# P7 projection on the simulator's photo sets (METHODS §4; issue 7 "Must show"):
#  1. the same scene's COLMAP text, COLMAP binary, Metashape XML and Bundler cameras give the same
#     detections (byte-identical DETECTIONS.json);
#  2. DR/R/P/FPR/MDR/F1 against the simulator's ground truth for the paper variant (IoU, score
#     ≥ 0.5) and the reference-code variant (intersection over either, score ≥ 0.95), with no
#     false-positive filter, the published 6-feature SVM, and 4-/6-feature SVMs fitted here with
#     `fruitcloud train --sfm` on a second scene (other seed, same segmenter);
#  3. P before/after the FP filter with the segmenter's injected errors off, at their defaults
#     and heavy (miss / merge / false-blob rates).
#   benches/project/eval_sim.sh [WORK_DIR=/tmp/fc-eval-sim]
# Env: TREES (2), RES (640x427), TEST_SEED (1), TRAIN_SEED (2), FRUITCLOUD (the binary; default
# $CARGO_TARGET_DIR/release/fruitcloud, built here). Writes benches/project/eval-results.md and
# deletes the simulated sets at the end (KEEP=1 keeps them).
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${1:-/tmp/fc-eval-sim}
TREES=${TREES:-2}; RES=${RES:-640x427}; TEST_SEED=${TEST_SEED:-1}; TRAIN_SEED=${TRAIN_SEED:-2}
PY=${FRUITCLOUD_PYTHON:-.venv/bin/python}
TGT=${CARGO_TARGET_DIR:-target}
if [ -z "${FRUITCLOUD:-}" ]; then
  cargo build --release -p fruitcloud
  FRUITCLOUD=$TGT/release/fruitcloud
fi
B=$FRUITCLOUD
mkdir -p "$W"
printf '[simulate.sfm]\nwrite_txt = false\n' > "$W/sim.toml"
sim() { # NAME SEED [segmenter flags...]
  local name=$1 seed=$2; shift 2
  [ -f "$W/$name/sfm/cloud.ply" ] || "$B" simulate --cameras --trees "$TREES" --seed "$seed" \
    --resolution "$RES" --config "$W/sim.toml" --out "$W/$name" "$@" --json > "$W/$name.sim.json"
}
sim train "$TRAIN_SEED"
sim test "$TEST_SEED"
sim test_clean "$TEST_SEED" --miss-rate 0 --merge-rate 0 --false-blobs 0
sim test_heavy "$TEST_SEED" --miss-rate 0.15 --merge-rate 0.6 --false-blobs 4
sim train_heavy "$TRAIN_SEED" --miss-rate 0.15 --merge-rate 0.6 --false-blobs 4

# FP models fitted on the training scenes, per variant and feature set.
train() { # OUT SET PRESET FEATURES
  local s="$W/$2"
  "$B" train --sfm --sfm-preset "$3" --features "$4" --cloud "$s/sfm/cloud.ply" \
    --cameras "$s/cameras/colmap_bin" --masks "$s/masks" --gt "$s/gt/annotations" \
    -o "$W/$1.json" --json > "$W/$1.train.json"
}
train fp4_paper train paper paper
train fp6_paper train paper reference
train fp6_reference train reference reference
train fp4_paper_heavy train_heavy paper paper
train fp6_reference_heavy train_heavy reference reference

run() { # TAG SET CAMERAS PRESET FP
  local s="$W/$2"
  "$B" project --cameras "$s/cameras/$3" --masks "$s/masks" --cloud "$s/sfm/cloud.ply" \
    --preset "$4" --fp-model "$5" --gt "$s/gt/annotations" -o "$W/$1.det.json" --json \
    > "$W/$1.sum.json"
}
# 1. Camera formats (paper, no filter; and reference with the published SVM).
for p in paper reference; do
  fp=none; [ $p = reference ] && fp=$PWD/crates/project/src/models/p7_fp_svm6.json
  run "fmt_${p}_colmap" test colmap "$p" "$fp"
  run "fmt_${p}_colmap_bin" test colmap_bin "$p" "$fp"
  run "fmt_${p}_metashape" test metashape.xml "$p" "$fp"
  run "fmt_${p}_bundler" test bundler.out "$p" "$fp"
done
# 2. Variants × FP models on the default-error test scene.
for p in paper reference; do
  run "var_${p}_none" test colmap_bin "$p" none
  run "var_${p}_pub6" test colmap_bin "$p" "$PWD/crates/project/src/models/p7_fp_svm6.json"
  run "var_${p}_fp4" test colmap_bin "$p" "$W/fp4_paper.json"
  run "var_${p}_fp6" test colmap_bin "$p" "$W/fp6_$([ $p = paper ] && echo paper || echo reference).json"
done
# 3. Segmenter errors: P before/after the filter.
for e in clean heavy; do
  for p in paper reference; do
    run "err_${e}_${p}_none" "test_$e" colmap_bin "$p" none
    run "err_${e}_${p}_pub6" "test_$e" colmap_bin "$p" "$PWD/crates/project/src/models/p7_fp_svm6.json"
  done
  run "err_${e}_paper_fp4" "test_$e" colmap_bin paper "$W/fp4_paper.json"
  run "err_${e}_reference_fp6" "test_$e" colmap_bin reference "$W/fp6_reference.json"
done
run err_heavy_paper_fp4h test_heavy colmap_bin paper "$W/fp4_paper_heavy.json"
run err_heavy_reference_fp6h test_heavy colmap_bin reference "$W/fp6_reference_heavy.json"

"$PY" - "$W" "$TREES" "$RES" "$TEST_SEED" "$TRAIN_SEED" > benches/project/eval-results.md <<'EOF'
import hashlib, json, os, subprocess, sys, datetime
W, trees, res, test_seed, train_seed = sys.argv[1:6]
J = lambda n: json.load(open(os.path.join(W, n)))
md5 = lambda n: hashlib.md5(open(os.path.join(W, n), "rb").read()).hexdigest()
sims = {k: J(f"{k}.sim.json")["photos"] for k in ["train", "test", "test_clean", "test_heavy", "train_heavy"]}
print(f"# P7 projection on simulated photo sets — {datetime.date.today()} (benches/project/eval_sim.sh)\n")
print(f"Scenes: `fruitcloud simulate --cameras --trees {trees} --resolution {res}` with `[simulate.sfm] write_txt = false`;")
print(f"test seed {test_seed}, training seed {train_seed} (a different orchard). Segmenter errors: default")
print("(miss 0.04, merge 0.3, 1 false blob per photo), clean (`--miss-rate 0 --merge-rate 0 --false-blobs 0`;")
print("border noise stays), heavy (`--miss-rate 0.15 --merge-rate 0.6 --false-blobs 4`). Metrics: `fruitcloud project")
print("--gt gt/annotations` (TP = detection with > 50 % of its points in one GT box, one per fruit; MD = extra")
print("detections of a detected fruit; DR = fruits hit / fruits, R = TP/T, P = TP/D, FPR = FP/D, MDR = MD/D).\n")
print("| scene | photos | SfM points | fruit points | fruit instances | merged instances | false blobs | missed views |")
print("|---|---|---|---|---|---|---|---|")
for k, p in sims.items():
    print(f"| {k} | {p['photos']} | {p['sfm_points']} | {p['sfm_fruit_points']} | {p['detections_fruit']} | {p['detections_merged']} | {p['detections_false_blob']} | {p['missed_views']} |")
print("\n## 1. Camera formats of one scene give the same detections\n")
print("| variant | camera file | detections | md5 of DETECTIONS.json |")
print("|---|---|---|---|")
ok = True
for p in ["paper", "reference"]:
    h = set()
    for c in ["colmap", "colmap_bin", "metashape", "bundler"]:
        s = J(f"fmt_{p}_{c}.sum.json"); d = md5(f"fmt_{p}_{c}.det.json"); h.add(d)
        print(f"| {p} | {c} | {s['detections']} | `{d}` |")
    ok &= len(h) == 1
print(f"\nIdentical across the four formats: **{'yes' if ok else 'NO'}**.\n")
def row(tag, label):
    s = J(f"{tag}.sum.json"); m = s["metrics"]; sm = s["summary"]
    return (f"| {label} | {sm['before_fp']} | {sm['detections']} | {m['dr']:.3f} | {m['recall']:.3f} | {m['precision']:.3f} | "
            f"{m['fpr']:.3f} | {m['mdr']:.3f} | {m['f1']:.3f} | {m['tp']} / {m['fp']} / {m['md']} |")
H = "| variant · FP filter | before FP | detections | DR | R | P | FPR | MDR | F1 | TP / FP / MD |\n|---|---|---|---|---|---|---|---|---|---|"
T = J("var_paper_none.sum.json")["metrics"]["fruits"]
print(f"## 2. Paper and reference-code variants (default segmenter errors, {T} annotated fruits)\n")
print(H)
for p, name in [("paper", "paper (IoU > 0.5, score ≥ 0.5)"), ("reference", "reference (either > 0.5, score ≥ 0.95)")]:
    print(row(f"var_{p}_none", f"{name} · none"))
    print(row(f"var_{p}_pub6", f"{name} · published 6-feature SVM"))
    print(row(f"var_{p}_fp4", f"{name} · 4-feature SVM (train --sfm, paper detections)"))
    print(row(f"var_{p}_fp6", f"{name} · 6-feature SVM (train --sfm, {p} detections)"))
print("\n## 3. Injected segmenter errors: precision before → after the FP filter\n")
print(H)
for e in ["clean", "heavy"]:
    for p in ["paper", "reference"]:
        print(row(f"err_{e}_{p}_none", f"{e} · {p} · none"))
        print(row(f"err_{e}_{p}_pub6", f"{e} · {p} · published 6-feature SVM"))
    print(row(f"err_{e}_paper_fp4", f"{e} · paper · 4-feature SVM (trained, default errors)"))
    print(row(f"err_{e}_reference_fp6", f"{e} · reference · 6-feature SVM (trained, default errors)"))
print(row("err_heavy_paper_fp4h", "heavy · paper · 4-feature SVM (trained on heavy errors)"))
print(row("err_heavy_reference_fp6h", "heavy · reference · 6-feature SVM (trained on heavy errors)"))
print("\n### Models fitted by `fruitcloud train --sfm`\n")
print("| model | training scene | variant | features | detections | fruits | train accuracy |")
print("|---|---|---|---|---|---|---|")
for n, sc in [("fp4_paper", "train"), ("fp6_paper", "train"), ("fp6_reference", "train"), ("fp4_paper_heavy", "train_heavy"), ("fp6_reference_heavy", "train_heavy")]:
    t = J(f"{n}.train.json")
    print(f"| {n} | {sc} | {t['projection_variant']} | {', '.join(t['features'])} | {t['report']['samples']} | {t['report']['fruits']} | {t['report']['train_accuracy']:.3f} |")
print("\nMultiview association at work (default errors, `summary` of the runs without a filter):\n")
print("| variant | mask instances | below score | new | merged into a detection | unified | dropped < 10 pts | split |")
print("|---|---|---|---|---|---|---|---|")
for p in ["paper", "reference"]:
    s = J(f"var_{p}_none.sum.json")["summary"]
    print(f"| {p} | {s['instances']} | {s['instances_below_score']} | {s['new_detections']} | {s['merged']} | {s['unified']} | {s['dropped_small']} | {s['split']} |")
print("\nCommand: `benches/project/eval_sim.sh` (" + subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip() + ")")
EOF
cat benches/project/eval-results.md
[ -n "${KEEP:-}" ] || rm -rf "$W"
