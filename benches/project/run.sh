#!/usr/bin/env bash
# P7 projection speed: Rust (project::multiview) vs the vectorised numpy implementation of the
# same algorithm (numpy_project.py), side by side in one run on one generated scene.
#   benches/project/run.sh [SCENE_DIR=/tmp/projbench] [N_PHOTOS=582] [N_POINTS=1000000] [REPEATS=3]
# Env: PEER_PHOTOS (photos for the numpy peer and the Rust run it is compared with; default
# N_PHOTOS — the numpy peer takes ~1 s of CPU per photo), NUMPY_REPEATS (1), NICE (niceness of
# the timed runs, default 0).
# Every timing includes reading the cloud, the cameras and every mask PNG from disk. Each run is
# timed by /usr/bin/time: wall and CPU (user + sys) seconds; the load average and the runnable
# processes by niceness (ps) are sampled before every run, so a reader can tell how contended the
# 2 cores were. Appends to benches/project/results-<date>.md (medians).
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR=${1:-/tmp/projbench}; N=${2:-582}; P=${3:-1000000}; REP=${4:-3}
M=${PEER_PHOTOS:-$N}
PY=${FRUITCLOUD_PYTHON:-.venv/bin/python}
TGT=${CARGO_TARGET_DIR:-target}
NI=${NICE:-0}
cargo build --release -p project --example project_bench_scene --example project_bench_run
[ -f "$DIR/cloud.npy" ] || "$TGT/release/examples/project_bench_scene" "$DIR" "$N" "$P"
T=$(mktemp)
LOADS=()
load() { # "load1 (R runnable at nice 0, S at nice > 0, excluding ps)"
  local l r0 r1
  l=$(cut -d' ' -f1 /proc/loadavg)
  r0=$(ps -eo stat=,ni= | awk '$1 ~ /^R/ && $2 <= 0' | wc -l)
  r1=$(ps -eo stat=,ni= | awk '$1 ~ /^R/ && $2 > 0' | wc -l)
  LOADS+=("$l/${r0}r0/${r1}rN")
}
# timed CMD... → sets WALL CPU DETS
timed() {
  load
  nice -n "$NI" /usr/bin/time -f '%e %U %S' -o "$T" "$@" > "$T.json"
  read -r WALL U S < "$T"
  CPU=$(echo "$U + $S" | bc -l)
  DETS=$("$PY" -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d.get("before_fp"), "->", d.get("detections"))' "$T.json")
}
full=(); fullc=(); sub=(); subc=(); numpy=(); numpyc=(); dets=""
for _ in $(seq "$REP"); do
  timed "$TGT/release/examples/project_bench_run" "$DIR" "$N"; full+=("$WALL"); fullc+=("$CPU"); dets="rust($N) $DETS"
  if [ "$M" != "$N" ]; then
    timed "$TGT/release/examples/project_bench_run" "$DIR" "$M"; sub+=("$WALL"); subc+=("$CPU"); dets="$dets, rust($M) $DETS"
  fi
done
for _ in $(seq "${NUMPY_REPEATS:-1}"); do
  timed env OMP_NUM_THREADS=1 "$PY" benches/project/numpy_project.py "$DIR" "$M"; numpy+=("$WALL"); numpyc+=("$CPU"); dets="$dets, numpy($M) $DETS"
done
rm -f "$T" "$T.json"
med() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
R=$(med "${full[@]}"); RC=$(med "${fullc[@]}"); NP=$(med "${numpy[@]}"); NPC=$(med "${numpyc[@]}")
if [ "$M" != "$N" ]; then RS=$(med "${sub[@]}"); RSC=$(med "${subc[@]}"); else RS=$R; RSC=$RC; fi
OUT=benches/project/results-$(date +%F).md
{
  echo
  echo "### $(date -u '+%F %H:%M UTC') — benches/project/run.sh $DIR $N $P $REP (PEER_PHOTOS=$M, nice $NI)"
  echo
  echo "| photos | points | rust wall s | rust CPU s | peer photos | rust wall s (peer's photos) | rust CPU s (peer's photos) | numpy wall s | numpy CPU s | wall ratio | CPU ratio | cores |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
  echo "| $N | $P | $R | $RC | $M | $RS | $RSC | $NP | $NPC | $(echo "$NP / $RS" | bc -l | cut -c1-5) | $(echo "$NPC / $RSC" | bc -l | cut -c1-5) | $(nproc) |"
  echo
  echo "runs (wall/CPU s): rust($N) $(paste -d/ <(printf '%s\n' "${full[@]}") <(printf '%s\n' "${fullc[@]}") | tr '\n' ' ');"
  [ "$M" != "$N" ] && echo "rust($M) $(paste -d/ <(printf '%s\n' "${sub[@]}") <(printf '%s\n' "${subc[@]}") | tr '\n' ' ');"
  echo "numpy($M) $(paste -d/ <(printf '%s\n' "${numpy[@]}") <(printf '%s\n' "${numpyc[@]}") | tr '\n' ' ')."
  echo "Load before each run (1-min load average / runnable processes at nice ≤ 0 / at nice > 0): ${LOADS[*]}."
  echo "Detections (before FP -> after): $dets."
} | tee -a "$OUT"
