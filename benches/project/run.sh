#!/usr/bin/env bash
# P7 projection speed: Rust (project::multiview) vs the vectorised numpy implementation of the
# same algorithm (numpy_project.py), side by side in one run on one generated scene.
#   benches/project/run.sh [SCENE_DIR=/tmp/projbench] [N_PHOTOS=582] [N_POINTS=1000000] [REPEATS=3]
# Env: PEER_PHOTOS (photos for the numpy peer and the Rust run it is compared with; default
# N_PHOTOS — the numpy peer takes ~1 s per photo), NUMPY_REPEATS (1).
# Every timing includes reading the cloud, the cameras and every mask PNG from disk.
# Writes benches/project/results-<date>.md (medians).
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR=${1:-/tmp/projbench}; N=${2:-582}; P=${3:-1000000}; REP=${4:-3}
M=${PEER_PHOTOS:-$N}
PY=${FRUITCLOUD_PYTHON:-.venv/bin/python}
TGT=${CARGO_TARGET_DIR:-target}
cargo build --release -p project --example project_bench_scene --example project_bench_run
[ -f "$DIR/cloud.npy" ] || "$TGT/release/examples/project_bench_scene" "$DIR" "$N" "$P"
secs() { "$PY" -c 'import json,sys; d=json.load(sys.stdin); print(d["seconds"], d.get("detections"))'; }
full=(); sub=(); numpy=(); dets=""
for _ in $(seq "$REP"); do
  read -r s d < <("$TGT/release/examples/project_bench_run" "$DIR" "$N" | secs); full+=("$s"); dets="rust $d"
  if [ "$M" != "$N" ]; then
    read -r s d < <("$TGT/release/examples/project_bench_run" "$DIR" "$M" | secs); sub+=("$s")
  fi
done
for _ in $(seq "${NUMPY_REPEATS:-1}"); do
  read -r s d < <("$PY" benches/project/numpy_project.py "$DIR" "$M" | secs); numpy+=("$s"); dets="$dets, numpy($M) $d"
done
med() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
R=$(med "${full[@]}"); NP=$(med "${numpy[@]}")
if [ "$M" != "$N" ]; then RS=$(med "${sub[@]}"); else RS=$R; fi
OUT=benches/project/results-$(date +%F).md
{
  echo "| photos | points | rust median s | peer photos | rust s (peer's photos) | numpy median s | ratio | cores | load avg |"
  echo "|---|---|---|---|---|---|---|---|---|"
  echo "| $N | $P | $R | $M | $RS | $NP | $(echo "$NP / $RS" | bc -l | cut -c1-5) | $(nproc) | $(cut -d' ' -f1-3 /proc/loadavg) |"
  echo
  echo "runs: rust ${full[*]}; rust($M) ${sub[*]:-}; numpy ${numpy[*]}; detections: $dets"
} | tee -a "$OUT"
