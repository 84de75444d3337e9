#!/usr/bin/env bash
# P7 projection speed on the simulator's own masks (issue 7, Must show → Speed): the simulator's
# Fuji-SfM-like rig of the 11-tree row at 5184×3456 (636 photos: 53 positions 0.22 m apart per
# side × 6 pitches), rendered masks-only (`fruitcloud simulate --cameras --masks-only`: truth
# masks, segmenter masks with their error kinds + STEM.json scores, COLMAP/Metashape/Bundler
# cameras, the SfM-like cloud of the same scene), then `fruitcloud project` (the real CLI) with
# the masks of PHOTOS of them (582, the thesis's count: the first 582 in COLMAP order; the other
# cameras have no mask and are counted skips) onto the 1M-point SfM cloud with the CLI default,
# once more with all of them, and the numpy peer (numpy_project.py, the paper's settings) side by
# side with `fruitcloud project --preset paper` on a subset of those photos.
#   benches/project/run_sim.sh [WORK=/tmp/p7sim] [REPEATS=3]
# Env: PHOTOS (582), PEER_PHOTOS (20: every (PHOTOS/20)-th of them, for the numpy peer and the
# Rust run compared with it), NUMPY_REPEATS (1: the first rounds that also run the peer), RENDER_ONLY (1: stop after the render), RES
# (5184x3456), SFM_SPACING (0.015 m: ~1.5M points before the cut), POINTS (1000000:
# sfm.max_points, a seeded uniform subset), SEED (1), NICE (0), FRUITCLOUD (the binary; default
# $CARGO_TARGET_DIR/release/fruitcloud, built here), KEEP (1 keeps WORK).
# The render is not timed by the must-show; its time is printed. Every projection timing
# includes reading the cloud, the cameras and every mask PNG, and writing DETECTIONS.json; wall
# and CPU (user + sys) seconds by /usr/bin/time, load sampled before each run. The metrics run
# (--gt) is separate from the timed runs. Appends to benches/project/results-<date>.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${1:-/tmp/p7sim}; REP=${2:-3}
NP7=${PHOTOS:-582}; M=${PEER_PHOTOS:-20}; RES=${RES:-5184x3456}; SP=${SFM_SPACING:-0.015}
P=${POINTS:-1000000}; SEED=${SEED:-1}; NI=${NICE:-0}
PY=${FRUITCLOUD_PYTHON:-.venv/bin/python}
TGT=${CARGO_TARGET_DIR:-target}
if [ -z "${FRUITCLOUD:-}" ]; then
  cargo build --release -p fruitcloud
  FRUITCLOUD=$TGT/release/fruitcloud
fi
B=$FRUITCLOUD
S=$W/sim
mkdir -p "$W"
T=$(mktemp)
if [ ! -f "$S/sfm/cloud.ply" ]; then
  printf '[simulate.sfm]\nspacing_m = %s\nmax_points = %s\nwrite_txt = false\n' "$SP" "$P" > "$W/sim.toml"
  /usr/bin/time -f '%e %U %S %M' -o "$T" "$B" simulate --cameras --masks-only --seed "$SEED" \
    --resolution "$RES" --config "$W/sim.toml" --out "$S" --json > "$W/sim.json"
  read -r RW RU RS RM < "$T"
  echo "render (masks-only, load $(cut -d' ' -f1-3 /proc/loadavg) at the end): wall $RW s, CPU $(echo "$RU + $RS" | bc -l) s, peak RSS $((RM / 1024)) MB" | tee "$W/render.txt"
fi
[ "${RENDER_ONLY:-0}" = 1 ] && exit 0
RENDER=$(cat "$W/render.txt" 2>/dev/null || echo "render: reused $S")
NALL=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["photos"]["photos"])' "$W/sim.json")
NPTS=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["photos"]["sfm_points"])' "$W/sim.json")
# Photo sets as mask directories of links (cameras and cloud shared; a camera without a mask is
# a counted skip for both implementations): run/ = the first PHOTOS photos in COLMAP image
# order, peer/ = every (PHOTOS/M)-th of those.
subset() { # DIR FIRST COUNT
  rm -rf "$1"; mkdir -p "$1/masks"
  ln -s "$S/sfm" "$1/sfm"; ln -s "$S/cameras" "$1/cameras"
  "$PY" - "$S" "$1/masks" "$2" "$3" <<'PYEOF'
import os, sys
s, out, first, m = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
names = []
# Two lines per image; the second (its 2D points) may be empty, so only comments are dropped.
lines = [l for l in open(os.path.join(s, "cameras/colmap/images.txt")) if not l.startswith("#")]
for l in lines[0::2]:
    t = l.split(); names.append((int(t[0]), os.path.splitext(" ".join(t[9:]))[0]))
names = sorted(names)[:first]
step = max(1, len(names) // m)
for _, stem in names[::step][:m]:
    for ext in (".png", ".json"):
        os.symlink(os.path.join(s, "masks", stem + ext), os.path.join(out, stem + ext))
PYEOF
}
N=$(( NP7 < NALL ? NP7 : NALL ))
subset "$W/run" "$N" "$N"
subset "$W/peer" "$N" "$M"
LOADS=()
load() { # "load1/(R runnable at nice 0)r0/(R at nice > 0)rN"
  local l r0 r1
  l=$(cut -d' ' -f1 /proc/loadavg)
  r0=$(ps -eo stat=,ni= | awk '$1 ~ /^R/ && $2 <= 0' | wc -l)
  r1=$(ps -eo stat=,ni= | awk '$1 ~ /^R/ && $2 > 0' | wc -l)
  LOADS+=("$l/${r0}r0/${r1}rN")
}
timed() { # timed CMD... → WALL CPU DETS
  load
  nice -n "$NI" /usr/bin/time -f '%e %U %S' -o "$T" "$@" > "$T.json"
  read -r WALL U S2 < "$T"
  CPU=$(echo "$U + $S2" | bc -l)
  DETS=$("$PY" -c 'import json,sys; d=json.load(open(sys.argv[1])); s=d.get("summary", d); print(s.get("before_fp"), "->", d.get("detections"))' "$T.json")
}
rust() { # DIR [FLAGS...] → the fruitcloud project command line in RUST (timed runs it: no shell function)
  local d=$1; shift
  RUST=("$B" project --cameras "$d/cameras/colmap" --masks "$d/masks" --cloud "$d/sfm/cloud.ply"
    "$@" -o "$W/dets.json" --json)
}
# The PHOTOS runs: the CLI default (what a user runs: the transfer preset and its view-share
# filter). The runs beside the numpy peer: `--preset paper` (the peer's algorithm: IoU
# association, published 6-feature SVM). Interleaved: each round runs both, then the peer while
# NUMPY_REPEATS lasts.
full=(); fullc=(); sub=(); subc=(); numpy=(); numpyc=(); dets=""; ndets="numpy not run"
for r in $(seq "$REP"); do
  rust "$W/run"; timed "${RUST[@]}"; full+=("$WALL"); fullc+=("$CPU"); dets="rust($N) $DETS"
  rust "$W/peer" --preset paper; timed "${RUST[@]}"; sub+=("$WALL"); subc+=("$CPU"); dets="$dets, rust paper($M) $DETS"
  if [ "$r" -le "${NUMPY_REPEATS:-1}" ]; then
    timed env OMP_NUM_THREADS=1 "$PY" benches/project/numpy_project.py "$W/peer"; numpy+=("$WALL"); numpyc+=("$CPU"); ndets="numpy($M) $DETS"
  fi
done
dets="$dets, $ndets"
rust "$S"; timed "${RUST[@]}"; ALLW=$WALL; ALLC=$CPU; dets="$dets, rust($NALL) $DETS"
# Metrics against the simulator's ground truth (separate from the timed runs).
"$B" project --cameras "$S/cameras/colmap" --masks "$W/run/masks" --cloud "$S/sfm/cloud.ply" \
  --gt "$S/gt/annotations" -o "$W/dets.json" --json > "$W/metrics.json"
"$B" project --cameras "$S/cameras/colmap" --masks "$S/masks" --cloud "$S/sfm/cloud.ply" \
  --gt "$S/gt/annotations" -o "$W/dets.json" --json > "$W/metrics_all.json"
metrics() {
  "$PY" -c 'import json,sys; d=json.load(open(sys.argv[1])); m=d["metrics"]; print("DR %.3f, R %.3f, P %.3f, FPR %.3f, MDR %.3f, F1 %.3f (fruits %d, TP %d, FP %d, MD %d; %d detections, %s before FP)" % (m["dr"], m["recall"], m["precision"], m["fpr"], m["mdr"], m["f1"], m["fruits"], m["tp"], m["fp"], m["md"], d["detections"], d["summary"]["before_fp"]))' "$1"
}
MET=$(metrics "$W/metrics.json"); MET_ALL=$(metrics "$W/metrics_all.json")
rm -f "$T" "$T.json"
med() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
R=$(med "${full[@]}"); RC=$(med "${fullc[@]}"); RS=$(med "${sub[@]}"); RSC=$(med "${subc[@]}")
NP=$(med "${numpy[@]}"); NPC=$(med "${numpyc[@]}")
OUT=benches/project/results-$(date +%F).md
{
  echo
  echo "### $(date -u '+%F %H:%M UTC') — benches/project/run_sim.sh $W $REP (simulator masks, PHOTOS=$N, PEER_PHOTOS=$M, nice $NI)"
  echo
  echo "Input: \`fruitcloud simulate --cameras --masks-only --seed $SEED --resolution $RES\` with"
  echo "\`[simulate.sfm] spacing_m = $SP, max_points = $P\` ($NALL photos, $NPTS SfM points). $RENDER."
  echo "Timed: \`fruitcloud project --cameras sim/cameras/colmap --masks run/masks --cloud sim/sfm/cloud.ply -o dets.json --json\`"
  echo "(the default: transfer preset, view-share filter; run/masks = the first $N photos' masks, the other $((NALL - N)) cameras"
  echo "counted skips); peer: \`numpy_project.py peer/\` (OMP_NUM_THREADS=1; paper settings, published SVM) on every $((N / M))-th"
  echo "of those photos' masks, beside the same CLI with \`--preset paper\` (the peer's algorithm) on the same subset."
  echo "All $NALL photos (one run, default): $ALLW s wall, $ALLC CPU s."
  echo
  echo "| photos | points | rust wall s | rust CPU s | peer photos | rust paper wall s (peer's photos) | rust paper CPU s (peer's photos) | numpy wall s | numpy CPU s | wall ratio | CPU ratio | cores |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
  echo "| $N | $NPTS | $R | $RC | $M | $RS | $RSC | $NP | $NPC | $(echo "$NP / $RS" | bc -l | cut -c1-5) | $(echo "$NPC / $RSC" | bc -l | cut -c1-5) | $(nproc) |"
  echo
  echo "runs (wall/CPU s): rust($N) $(paste -d/ <(printf '%s\n' "${full[@]}") <(printf '%s\n' "${fullc[@]}") | tr '\n' ' ');"
  echo "rust paper($M) $(paste -d/ <(printf '%s\n' "${sub[@]}") <(printf '%s\n' "${subc[@]}") | tr '\n' ' ');"
  echo "numpy($M) $(paste -d/ <(printf '%s\n' "${numpy[@]}") <(printf '%s\n' "${numpyc[@]}") | tr '\n' ' ')."
  echo "Load before each run (1-min load average / runnable processes at nice ≤ 0 / at nice > 0): ${LOADS[*]}."
  echo "Detections (before FP -> after): $dets."
  echo "Against the simulator's ground truth (\`--gt sim/gt/annotations\`): $N photos: $MET; all $NALL photos: $MET_ALL."
} | tee -a "$OUT"
[ "${KEEP:-0}" = 1 ] || rm -rf "$W"
