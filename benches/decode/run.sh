#!/usr/bin/env bash
# Decode benchmark: fruitcloud vs velodyne_decoder on the real GRAP capture and a generated
# capture (default 1024 MB), median of RUNS runs; results in benches/decode/results-<date>.md.
# Usage: benches/decode/run.sh [SIZE_MB] [RUNS]     (env: CARGO_TARGET_DIR, PYTHON)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
size_mb="${1:-1024}"
runs="${2:-5}"
target="${CARGO_TARGET_DIR:-$root/target}"
python="${PYTHON:-$root/.venv/bin/python}"
shared="${FRUITCLOUD_SHARED:-$root/../shared}"
cd "$root"
cargo build --release -p fruitcloud -p pcap-velodyne --bin fruitcloud --example decode_bench --example gen_capture
big="${BENCH_TMP:-${TMPDIR:-/tmp}}/fruitcloud-bench-${size_mb}mb.pcap"
if [ ! -s "$big" ]; then
  "$target/release/examples/gen_capture" "$big" "$size_mb" vlp16 strongest
fi
"$python" "$here/bench.py" \
  --fruitcloud "$target/release/fruitcloud" \
  --example "$target/release/examples/decode_bench" \
  --runs "$runs" \
  --out "$here/results-$(date -u +%Y-%m-%d).md" \
  "grap=$shared/data/real/GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap=VLP16" \
  "generated=$big=VLP16"
