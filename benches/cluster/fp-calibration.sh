#!/usr/bin/env bash
# Calibration of the simulator's false positives (`[simulate.clutter]`, profile thesis; issue 17):
# H1 East + West rows with the thesis clutter (several seeds, TREES trees each), the plain P4
# pipeline before and after its false-positive thresholds (`--preset p4 --fp none` = P4 S+M2,
# `--preset p4` = S+M2+FPr, as benches/cluster/orchard.sh runs the ablation) and the P5 pipeline
# before and after its false-positive SVM (`--preset p5 --fp none` = FS, `--preset p5` = FS+FPr;
# SVMs trained on a row of another seed, as transfer.sh does), pooled over the seeds; the class
# reflectances over all points (truth clouds). Tables: benches/cluster/fp_calibration_tables.py;
# writes benches/cluster/fp-calibration.md.
# Usage: benches/cluster/fp-calibration.sh [OUT_DIR]   (release build; FRUITCLOUD_BIN=… to reuse a
# binary; SEEDS="21 22 23" TREES=4 TRAIN_SEED=6 CLUTTER=thesis override; ~5 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
out="${1:-/tmp/fruitcloud-fpcal}"
py="${FRUITCLOUD_PYTHON:-$root/.venv/bin/python}"
[ -x "$py" ] || py=python3
target="${CARGO_TARGET_DIR:-$root/target}"
if [ -n "${FRUITCLOUD_BIN:-}" ]; then
  fc=$FRUITCLOUD_BIN
else
  cargo build --release -p fruitcloud >&2
  fc="$target/release/fruitcloud"
fi
seeds=${SEEDS:-21 22 23}
trees=${TREES:-4}
train_seed=${TRAIN_SEED:-6}
clutter=${CLUTTER:-thesis}
mkdir -p "$out"

# row NAME SEED → $out/NAME/{sim,row.las}
row() {
  local d="$out/$1"
  mkdir -p "$d"
  if [ ! -f "$d/row.las" ]; then
    "$fc" simulate --trees "$trees" --seed "$2" --passes h1-e,h1-w --clutter "$clutter" \
      --out "$d/sim" --json > "$d/simulate.json" 2> /dev/null
    "$fc" georef --lidar "$d/sim/lidar/h1-e.pcap" --lidar "$d/sim/lidar/h1-w.pcap" \
      --gnss "$d/sim/gnss/h1-e.txt" --gnss "$d/sim/gnss/h1-w.txt" --utm-zone 31N \
      --lever-arm h1 -o "$d/row.las" --json > "$d/georef.json" 2> /dev/null
  fi
}

# run NAME VARIANT FLAGS... → $out/NAME/VARIANT.json
run() {
  local d="$out/$1" v=$2
  shift 2
  "$fc" detect "$d/row.las" --gt "$d/sim/gt/annotations" --no-cloud -o "$d/det_$v.json" \
    --json "$@" > "$d/$v.json" 2> /dev/null
}

row train "$train_seed"
if [ ! -f "$out/train/models.json" ]; then
  "$fc" train --cloud "$out/train/row.las" --gt "$out/train/sim/gt/annotations" \
    -o "$out/train/models.json" --json > "$out/train/train.json" 2> /dev/null
fi
names=()
for s in $seeds; do
  name="seed$s"
  names+=("$name")
  row "$name" "$s"
  run "$name" p4_m2 --preset p4 --fp none
  run "$name" p4_m2_fpr --preset p4
  run "$name" p5_fs --preset p5 --fp none --model "$out/train/models.json"
  run "$name" p5_fpr --preset p5 --model "$out/train/models.json"
  run "$name" default
  run "$name" fp_none --fp none
done
"$py" "$root/benches/cluster/fp_calibration_tables.py" "$out" "$clutter" "$trees" "$train_seed" \
  "${names[@]}" > "$root/benches/cluster/fp-calibration.md.new"
mv "$root/benches/cluster/fp-calibration.md.new" "$root/benches/cluster/fp-calibration.md"
echo "wrote benches/cluster/fp-calibration.md" >&2
