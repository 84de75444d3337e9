#!/usr/bin/env bash
# Whole commands side by side with the tools a user would run instead (issue 21):
#   bash benches/throughput/run.sh [--base OLD_FRUITCLOUD] [throughput.py options: --repeat 7 --only georef]
# 1. builds fruitcloud in release (unless $FRUITCLOUD_BIN names a binary);
# 2. generates the inputs in $BENCH_WORK (default /dev/shm/fruitcloud-throughput, reused): the simulated
#    11-tree row (fruitcloud simulate --trees 11, passes h1-e + h1-w), its pass h1-e georeferenced
#    as binary PLY and LAS (the "row" of the convert and detect cases), 1.5 M of its points as an
#    (n, 3) float32 .npy;
# 3. runs every case with fruitcloud (and the --base binary, "before") and its peer, interleaved, and
#    writes benches/throughput/results-$(date +%F).md. Delete $BENCH_WORK afterwards (~1.5 GB).
# Peers: velodyne_decoder, numpy + laspy (the test venv), Open3D when importable.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
py="${FRUITCLOUD_PYTHON:-$root/.venv/bin/python}"
# Default on tmpfs: on a shared machine the disk's writeback (other builds) would be measured,
# not the writers; the issue's targets are "from the page cache".
work="${BENCH_WORK:-/dev/shm/fruitcloud-throughput}"
target="${CARGO_TARGET_DIR:-$root/target}"
fc="${FRUITCLOUD_BIN:-}"
if [ -z "$fc" ]; then
    cargo build --release --quiet -p fruitcloud
    fc="$target/release/fruitcloud"
fi
mkdir -p "$work"
sim="$work/sim"
if [ ! -f "$sim/scene.json" ]; then
    "$fc" simulate --trees 11 --out "$sim" --json > "$work/simulate.json"
fi
zone=$("$py" "$root/benches/cluster/orchard_tables.py" zone "$sim/scene.json")
pass=(--lidar "$sim/lidar/h1-e.pcap" --gnss "$sim/gnss/h1-e.txt" --utm-zone "$zone")
[ -f "$work/row.ply" ] || "$fc" georef "${pass[@]}" -o "$work/row.ply" --json > /dev/null
[ -f "$work/row.las" ] || "$fc" georef "${pass[@]}" -o "$work/row.las" --json > /dev/null
"$py" - "$work" "$sim" "$zone" "$root" <<'EOF'
import json, os, sys
import numpy as np
sys.path.insert(0, os.path.join(sys.argv[4], "benches", "throughput"))
from peers import read_ply
work, sim, zone, root = sys.argv[1:5]
npy = os.path.join(work, "sor_1m5.npy")
v = read_ply(os.path.join(work, "row.ply"))
if not os.path.exists(npy):
    # 1.5 M unfiltered points of the row, local metres (float32), as the SOR kernels take them.
    pts = np.stack([v["x"] - v["x"][0], v["y"] - v["y"][0], v["z"] - v["z"][0]], axis=1)[:1_500_000]
    np.save(npy, pts.astype(np.float32))
pcap = os.path.join(sim, "lidar", "h1-e.pcap")
real = os.path.join(root, "..", "shared", "data", "real", "GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap")
json.dump({
    "pcap": pcap, "gnss": os.path.join(sim, "gnss", "h1-e.txt"), "zone": zone,
    "row_ply": os.path.join(work, "row.ply"), "row_las": os.path.join(work, "row.las"),
    "gt": os.path.join(sim, "gt", "annotations"), "sor_npy": npy,
    "real_pcap": real, "real_pcap_name": os.path.basename(real),
    "describe": f"simulated 11-tree row (seed default): pass h1-e pcap {os.path.getsize(pcap) / 1e6:.0f} MB; "
                f"the pass georeferenced as binary PLY {os.path.getsize(os.path.join(work, 'row.ply')) / 1e6:.0f} MB "
                f"({len(v) / 1e6:.2f} M points) and LAS {os.path.getsize(os.path.join(work, 'row.las')) / 1e6:.0f} MB; "
                f"SOR input: its first 1.5 M points.",
}, open(os.path.join(work, "inputs.json"), "w"))
EOF
exec "$py" "$root/benches/throughput/throughput.py" --bin "$fc" --work "$work" --python "$py" \
    --out "$root/benches/throughput/results-$(date -u +%F).md" "$@"
