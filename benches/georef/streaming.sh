#!/usr/bin/env bash
# Bounded-memory proof of `fruitcloud georef` (georef::stream): generates a VLP-16 capture far
# larger than the memory bound (default 2400 s: 2.1 GB of pcap, 694 M points, ≥ 32 GB if decoded
# whole) and its GNSS track, georeferences it with a release binary and reports the peak RSS
# (VmHWM sampled from /proc). Then a 10× shorter capture, to show the peak does not grow with
# the input. Needs ~4 GB free under GEOREF_STREAM_DIR (default /tmp).
#
# Usage: benches/georef/streaming.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
secs="${1:-2400}"
export GEOREF_STREAM_DIR="${GEOREF_STREAM_DIR:-/tmp}"
for s in "$secs" "$(( secs / 10 ))"; do
  GEOREF_STREAM_SECONDS="$s" cargo test --release -p fruitcloud --test georef -- \
    --ignored --exact cli_georef_streams_a_capture_larger_than_memory --nocapture 2>&1 \
    | grep -E "^(STREAM|generated capture)|test result|panicked"
done
