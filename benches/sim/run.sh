#!/usr/bin/env bash
# Simulator benchmark (results: benches/sim/results-*.md). Every case runs the release
# `fruitcloud simulate` RUNS times (default 3) and prints one line per run: wall, user, sys [s],
# peak RSS [KB] and the load average, so medians and CPU seconds can be compared on a busy box.
#   1. 2-tree photo set at 640x427 (renders, masks, camera files, SfM-like cloud)
#   2. one 5184x3456 photo (2 trees, East side, one position, one pitch)
#   3. 11-tree row, H1 East + West LiDAR (~7M points; pcap, MCAP, GNSS, truth PLY)
#   4. the calibration table (5 trees, plain P4 steps, sim example)
# Usage: benches/sim/run.sh [OUT_DIR] [RUNS]; BIN=path/to/fruitcloud compares another build
# (e.g. the previous one) in the same session.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/fruitcloud-sim-bench}"
runs="${2:-3}"
tgt="${CARGO_TARGET_DIR:-target}"
if [ -z "${BIN:-}" ]; then
  cargo build --release -p fruitcloud
  BIN="$tgt/release/fruitcloud"
fi
timed() { # NAME ARGS...: one line per run, outputs deleted afterwards
  local name="$1"; shift
  for i in $(seq "$runs"); do
    rm -rf "$out-$name"
    /usr/bin/time -f "$name wall %e user %U sys %S rss_kb %M" "$BIN" simulate "$@" \
      --out "$out-$name" --json > "$out-$name.json" 2> "$out-$name.err" || { cat "$out-$name.err"; exit 1; }
    echo "$(tail -1 "$out-$name.err") load $(cut -d' ' -f1 /proc/loadavg)"
    rm -rf "$out-$name"
  done
}
timed photos-2-trees-640x427 --trees 2 --cameras --resolution 640x427
printf '[simulate.cameras]\nsides = ["E"]\npitches_deg = [0.0]\nspacing_m = 100.0\n' > "$out-one.toml"
timed one-photo-5184x3456 --trees 2 --cameras --resolution 5184x3456 --config "$out-one.toml"
timed lidar-11-trees-h1-ew
if [ "${CALIBRATE:-0}" = 1 ]; then
  cargo build --release -p sim --examples
  for seed in 1 2; do "$tgt/release/examples/calibrate" 5 "$seed"; done
fi
