#!/usr/bin/env bash
# Bounded memory (issue 10): decode + georeference + detect a generated multi-GB capture of
# ≥ 50M points, streaming, with the peak resident memory of every step.
#   benches/stream/run.sh [WORK_DIR=/tmp/fruitcloud-stream] [TREES=64]
# 1. `fruitcloud simulate --trees TREES --passes h1-e,h1-w,h2-e,h2-w` (untimed; skipped when the
#    work dir already holds it): four VLP-16 pcaps + GNSS tracks + annotations;
# 2. `fruitcloud georef` per height (E+W passes merged, the height's lever arm) → two LAS clouds:
#    decode and georeference stream (bounded by georef.stream_chunk_points);
# 3. `fruitcloud detect` on both clouds with --gt: the files are read in chunks and only the
#    points above the reflectance threshold are held (cluster::stream); the labelled cloud is
#    written in a second streaming pass.
# Peak RSS from GNU time (%M). FC=path/to/fruitcloud skips the build. Appends a table to benches/stream/results-<date>.md.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
work="${1:-/tmp/fruitcloud-stream}"
trees="${2:-64}"
target="${CARGO_TARGET_DIR:-$root/target}"
py="${FRUITCLOUD_PYTHON:-$root/.venv/bin/python}"
if [ -n "${FC:-}" ]; then fc=$FC; else   # FC: a prebuilt fruitcloud binary
  cargo build --release --quiet -p fruitcloud
  fc="$target/release/fruitcloud"
fi
mkdir -p "$work"
declare -A WALL RSS
timed() { # NAME CMD...
  local name=$1; shift
  /usr/bin/time -f '%e %M' -o "$work/$name.time" "$@" > "$work/$name.json"
  read -r WALL[$name] RSS[$name] < "$work/$name.time"
  echo "$name: ${WALL[$name]} s, peak RSS $((RSS[$name] / 1024)) MB" >&2
}
if [ ! -f "$work/sim/gt/field_counts.csv" ]; then
  rm -rf "$work/sim"
  timed simulate "$fc" simulate --trees "$trees" --passes h1-e,h1-w,h2-e,h2-w --out "$work/sim" --json
  rm -f "$work"/sim/truth/*_points.ply   # 3-5 GB of truth clouds the run does not need
fi
zone=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["config"]["scene"]["utm_zone"])' "$work/sim/scene.json")
capture_mb=$(du -cm "$work"/sim/lidar/*.pcap | tail -1 | cut -f1)
for h in h1 h2; do
  timed "georef_$h" "$fc" georef --lidar "$work/sim/lidar/$h-e.pcap" --lidar "$work/sim/lidar/$h-w.pcap" \
    --gnss "$work/sim/gnss/$h-e.txt" --gnss "$work/sim/gnss/$h-w.txt" --utm-zone "${zone}N" \
    --lever-arm "$h" -o "$work/$h.las" --json
done
timed detect "$fc" detect "$work/h1.las" "$work/h2.las" --gt "$work/sim/gt/annotations" \
  -o "$work/row.las" --json
points=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["summary"]["n_input"])' "$work/detect.json")
kept=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["summary"]["n_reflectance"])' "$work/detect.json")
metrics=$("$py" - "$work/detect.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
m = d["metrics"]
print(f"{d['detections']} detections, P {m['precision']:.3f} R {m['recall']:.3f} F1 {m['f1']:.3f} "
      f"against {m['fruits']} annotated fruits")
PY
)
las_mb=$(du -cm "$work/h1.las" "$work/h2.las" | tail -1 | cut -f1)
out_mb=$(du -m "$work/row.las" | cut -f1)
mb() { echo $(( $1 / 1024 )); }
res="benches/stream/results-$(date +%F).md"
{
  echo
  echo "### $(date -u '+%F %H:%M UTC') — benches/stream/run.sh $work $trees ($(git rev-parse --short HEAD), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
  echo
  echo "Capture: 4 VLP-16 pcaps, ${capture_mb} MB; georeferenced LAS ${las_mb} MB; labelled output cloud ${out_mb} MB; ${points} points, ${kept} above the reflectance threshold; ${metrics}."
  echo
  echo "| step | wall s | peak RSS MB |"
  echo "|---|---|---|"
  [ -n "${WALL[simulate]:-}" ] && echo "| simulate (untimed input) | ${WALL[simulate]} | $(mb "${RSS[simulate]}") |"
  echo "| georef h1 (decode 2 pcaps + georeference → LAS) | ${WALL[georef_h1]} | $(mb "${RSS[georef_h1]}") |"
  echo "| georef h2 | ${WALL[georef_h2]} | $(mb "${RSS[georef_h2]}") |"
  echo "| detect (2 LAS → detections + labelled LAS, --gt) | ${WALL[detect]} | $(mb "${RSS[detect]}") |"
} >> "$res"
tail -12 "$res"
