#!/usr/bin/env bash
# P7 domain-shift suite (issue 18): the simulator at shifted settings — photo resolution, photo
# spacing, one pitch instead of six, SfM cloud density and noise, segmenter errors (miss / merge /
# false blobs / border noise), score calibration (scores near 1 vs spread out), lens distortion —
# and, per scene, the CLI default, each named variant (paper, reference, transfer; without a
# false-positive filter and with the published 6-feature SVM) and the oracle (the best of those
# rows on that scene's truth). Writes benches/project/transfer-results.md.
#   benches/project/transfer.sh [WORK_DIR=/tmp/fc-transfer]
# Env: TREES (1), SEEDS ("1 2 3": the base scene's seeds; shifted scenes use the first),
# SCENES (all; a space-separated subset of the names below), SIM_ONLY (1: simulate only), REUSE
# (1: keep the runs already in WORK_DIR), OUT_MD (benches/project/transfer-results.md: where the
# tables go; a subset run can write elsewhere), FRUITCLOUD (the binary; default
# $CARGO_TARGET_DIR/release/fruitcloud, built here), KEEP (1 keeps WORK_DIR).
# Scenes are rendered masks-only (`simulate --cameras --masks-only`: same masks, cameras and SfM
# cloud as the full render, no RGB) to keep the suite to minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${1:-/tmp/fc-transfer}
TREES=${TREES:-1}; SEEDS=${SEEDS:-"1 2 3"}
PY=${FRUITCLOUD_PYTHON:-python3}
TGT=${CARGO_TARGET_DIR:-target}
if [ -z "${FRUITCLOUD:-}" ]; then
  cargo build --release -p fruitcloud
  FRUITCLOUD=$TGT/release/fruitcloud
fi
B=$FRUITCLOUD
PUB=$PWD/crates/project/src/models/p7_fp_svm6.json
mkdir -p "$W"
FIRST=${SEEDS%% *}
# name|seed|resolution|TOML lines (\n-separated) added to [simulate.*] sections
SCENE_LIST=()
for s in $SEEDS; do SCENE_LIST+=("base_s$s|$s|640x427|"); done
SCENE_LIST+=(
  "res640|$FIRST|640x427|[simulate.sfm]\nspacing_m = 0.006"
  "res1280|$FIRST|1280x853|"
  "res2592|$FIRST|2592x1728|[simulate.sfm]\nspacing_m = 0.006"
  "res5184|$FIRST|5184x3456|[simulate.sfm]\nspacing_m = 0.006"
  "spacing011|$FIRST|640x427|[simulate.cameras]\nspacing_m = 0.11"
  "spacing044|$FIRST|640x427|[simulate.cameras]\nspacing_m = 0.44"
  "one_pitch|$FIRST|640x427|[simulate.cameras]\npitches_deg = [0.0]\nspacing_m = 0.11"
  "three_pitch|$FIRST|640x427|[simulate.cameras]\npitches_deg = [-15.0, 5.0, 25.0]"
  "sfm_sparse|$FIRST|1280x853|[simulate.sfm]\nspacing_m = 0.007\nnoise_m = 0.003"
  "sfm_12mm|$FIRST|640x427|[simulate.sfm]\nspacing_m = 0.012\nnoise_m = 0.004"
  "sfm_20mm|2|640x427|[simulate.sfm]\nspacing_m = 0.02\nnoise_m = 0.005"
  "sfm_noisy|$FIRST|640x427|[simulate.sfm]\nnoise_m = 0.005"
  "seg_clean|$FIRST|640x427|[simulate.segmenter]\nmiss_rate = 0.0\nmerge_rate = 0.0\nfalse_blobs_per_photo = 0.0"
  "seg_heavy|$FIRST|640x427|[simulate.segmenter]\nmiss_rate = 0.15\nmerge_rate = 0.6\nfalse_blobs_per_photo = 4.0\nborder_sd = 0.15"
  "scores_spread|$FIRST|640x427|[simulate.segmenter]\nscore_max = 0.92\nscore_sd = 0.12\nscore_occluded = 0.5\nfalse_blob_score = [0.3, 0.99]"
  "no_distortion|$FIRST|640x427|[simulate.cameras]\nradial_k = [0.0, 0.0]"
  "distortion|$FIRST|640x427|[simulate.cameras]\nradial_k = [-0.2, 0.05]"
)
WANT=${SCENES:-}
# variant tag|flags
VARIANTS=(
  "default|"
  "paper_none|--preset paper --fp-model none"
  "paper_pub6|--preset paper --fp-model $PUB"
  "reference_none|--preset reference --fp-model none"
  "reference_pub6|--preset reference --fp-model $PUB"
  "transfer|--preset transfer"
)
NAMES=()
for entry in "${SCENE_LIST[@]}"; do
  IFS='|' read -r name seed res toml <<< "$entry"
  if [ -n "$WANT" ] && [[ " $WANT " != *" $name "* ]]; then continue; fi
  NAMES+=("$name")
  s="$W/$name"
  if [ ! -f "$s/sfm/cloud.ply" ]; then
    # write_txt = false goes into the scene's [simulate.sfm] table (or a new one).
    if [[ "$toml" == *"[simulate.sfm]"* ]]; then
      toml=${toml/\[simulate.sfm\]/[simulate.sfm]\\nwrite_txt = false}
    else
      toml="[simulate.sfm]\nwrite_txt = false\n$toml"
    fi
    printf '%b\n' "$toml" > "$W/$name.toml"
    start=$(date +%s.%N)
    "$B" simulate --cameras --masks-only --trees "$TREES" --seed "$seed" --resolution "$res" \
      --config "$W/$name.toml" --out "$s" --json > "$W/$name.sim.json"
    echo "$(echo "$(date +%s.%N) - $start" | bc -l | cut -c1-6)" > "$W/$name.simtime"
  fi
  [ "${SIM_ONLY:-0}" = 1 ] && continue
  for v in "${VARIANTS[@]}"; do
    IFS='|' read -r tag flags <<< "$v"
    # REUSE=1 keeps the runs already done (WORK_DIR kept by KEEP=1).
    if [ "${REUSE:-0}" = 1 ] && [ -s "$W/$name.$tag.sum.json" ]; then continue; fi
    # The default run already is the transfer preset: reuse it.
    if [ "$tag" = transfer ] && grep -q '"provenance": "sfm:p7-transfer"' "$W/$name.default.sum.json"; then
      cp "$W/$name.default.sum.json" "$W/$name.$tag.sum.json"; continue
    fi
    # shellcheck disable=SC2086
    "$B" project --cameras "$s/cameras/colmap_bin" --masks "$s/masks" --cloud "$s/sfm/cloud.ply" \
      --gt "$s/gt/annotations" $flags -o "$W/$name.$tag.det.json" --json > "$W/$name.$tag.sum.json"
  done
  echo "$name done" >&2
done

[ "${SIM_ONLY:-0}" = 1 ] && exit 0
# The hand-written "## Reading" section (to the end of the file) survives a rerun as it was:
# update it by hand.
OUTMD=${OUT_MD:-benches/project/transfer-results.md}
READING=$(mktemp)
sed -n '/^## Reading/,$p' "$OUTMD" > "$READING" 2>/dev/null || true
"$PY" - "$W" "$TREES" "${NAMES[@]}" > "$OUTMD" <<'PYEOF'
import json, os, re, subprocess, sys, datetime
W, trees, names = sys.argv[1], sys.argv[2], sys.argv[3:]
J = lambda n: json.load(open(os.path.join(W, n)))
tags = ["default", "paper_none", "paper_pub6", "reference_none", "reference_pub6", "transfer"]
print(f"# P7 domain-shift suite — {datetime.date.today()} (benches/project/transfer.sh)\n")
print(f"Scenes: `fruitcloud simulate --cameras --masks-only --trees {trees}` with the settings of each row")
print("(`--resolution` where the settings start with one, `[simulate.*]` TOML in the script; everything else at the simulator's defaults: 640×427,")
print("0.22 m spacing, 6 pitches, SfM voxel 3.5 mm and noise 2 mm, miss 0.04 / merge 0.3 / 1 false")
print("blob per photo, scores near 0.995). Metrics: `fruitcloud project --gt` (TP = detection with > 50 %")
print("of its points in one truth box, one per fruit; DR = fruits hit / fruits).\n")
print("| scene | settings | photos | SfM points | fruit | default variant |")
print("|---|---|---|---|---|---|")
for n in names:
    p = J(f"{n}.sim.json")["photos"]
    d = J(f"{n}.default.sum.json")
    cfg = " ".join(l for l in open(os.path.join(W, f"{n}.toml")).read().splitlines() if l.strip() and l != "write_txt = false")
    cfg = "defaults" if cfg == "[simulate.sfm]" else re.sub(r"^\[simulate\.sfm\] (?=\[)", "", cfg).replace("|", "/")
    res = p.get("resolution", [640, 427])
    if res != [640, 427]:
        cfg = f"{res[0]}×{res[1]}" + ("" if cfg == "defaults" else f"; {cfg}")
    print(f"| {n} | {cfg.strip()} | {p['photos']} | {p['sfm_points']} | {J(f'{n}.paper_none.sum.json')['metrics']['fruits']} | {d['provenance']} + {d['fp_model']} |")
print("\n## F1 / R / P / DR per scene and variant\n")
print("Each cell: F1 (R / P / DR). `default` = `fruitcloud project` without --preset/--fp-model; `transfer`")
print("= `--preset transfer` (a copy of the default run when the default is that preset). `pub6` = the")
print("published 6-feature SVM of the reference code (`--fp-model crates/project/src/models/p7_fp_svm6.json`).")
print("Best = the best F1 of the four paper/reference rows on that scene (an oracle choice among the named")
print("variants, not a setting tuned on the scene's truth).\n")
print("| scene | " + " | ".join(tags) + " | best paper/reference | default − best |")
print("|---|" + "---|" * (len(tags) + 2))
gaps = []
worst = {t: [] for t in tags}
for n in names:
    cells, best = [], (-1, "")
    for t in tags:
        m = J(f"{n}.{t}.sum.json")["metrics"]
        cells.append(f"{m['f1']:.3f} ({m['recall']:.2f} / {m['precision']:.2f} / {m['dr']:.2f})")
        worst[t].append(m["f1"])
        if t not in ("default", "transfer") and m["f1"] > best[0]:
            best = (m["f1"], t)
    f = J(f"{n}.default.sum.json")["metrics"]["f1"]
    gaps.append(f - best[0])
    print(f"| {n} | " + " | ".join(cells) + f" | {best[0]:.3f} ({best[1]}) | {f - best[0]:+.3f} |")
print("\n| summary over scenes | " + " | ".join(tags) + " |")
print("|---|" + "---|" * len(tags))
print("| mean F1 | " + " | ".join(f"{sum(v)/len(v):.3f}" for v in worst.values()) + " |")
print("| min F1 | " + " | ".join(f"{min(v):.3f}" for v in worst.values()) + " |")
print(f"\nDefault at least the best paper/reference row − 0.02 on {sum(g >= -0.02 for g in gaps)} of {len(gaps)} scenes (smallest margin {min(gaps):+.3f}).\n")
print("### Warnings the default run printed (`warnings` of `project --json`)\n")
for n in names:
    w = J(f"{n}.default.sum.json").get("warnings", [])
    print(f"- {n}: " + ("; ".join(w) if w else "none"))
print("\n### False-positive filters: candidates they remove\n")
print("| scene | paper: before FP → kept | reference: before FP → kept | transfer (view share ≥ 0.1, no SVM): before → kept |")
print("|---|---|---|---|")
for n in names:
    c = []
    for p in ["paper_pub6", "reference_pub6", "transfer"]:
        s = J(f"{n}.{p}.sum.json")["summary"]
        c.append(f"{s['before_fp']} → {s['detections']}")
    print(f"| {n} | " + " | ".join(c) + " |")
up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
print(f"\nCommand: `benches/project/transfer.sh` on a shared, loaded machine ({up}); simulate seconds per scene: "
      + ", ".join(f"{n} {open(os.path.join(W, n + '.simtime')).read().strip()}" for n in names if os.path.exists(os.path.join(W, n + '.simtime'))) + ".")
PYEOF
if [ -s "$READING" ]; then { echo; cat "$READING"; } >> "$OUTMD"; fi
rm -f "$READING"
cat "$OUTMD"
[ -n "${KEEP:-}" ] || rm -rf "$W"
