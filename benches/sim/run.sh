#!/usr/bin/env bash
# Simulator benchmark: the full-density 11-tree row, H1 East + West (~7M points), every output
# written (pcap, MCAP, GNSS, truth PLY, annotations), then the calibration table (5 trees, plain
# P4 steps). Usage: benches/sim/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/fruitcloud-sim-bench}"
cargo build --release -p sim --examples
/usr/bin/time -v target/release/examples/simulate "$out" 11 h1-e,h1-w 2> "$out.time" | tee "$out.json"
grep -E "Elapsed|Maximum resident" "$out.time"
for seed in 1 2; do target/release/examples/calibrate 5 "$seed"; done

# Cameras: the 2-tree photo set at 640x427 (renders, masks, camera files, SfM-like cloud), three
# runs, and a single 5184x3456 photo (one position, one pitch). Medians go in the notes.
cargo build --release -p fruitcloud
bin="${CARGO_TARGET_DIR:-target}/release/fruitcloud"
for i in 1 2 3; do
  /usr/bin/time -f "photos-2-trees-640x427 %e s %M KB" "$bin" simulate --trees 2 --cameras \
    --out "$out-cam" --json > "$out-cam.json"
done
printf '[simulate.cameras]\nsides = ["E"]\npitches_deg = [0.0]\nspacing_m = 100.0\n' > "$out-one.toml"
for i in 1 2 3; do
  /usr/bin/time -f "one-photo-5184x3456 %e s %M KB" "$bin" simulate --trees 2 --cameras \
    --resolution 5184x3456 --config "$out-one.toml" --out "$out-one" --json > "$out-one.json"
done
