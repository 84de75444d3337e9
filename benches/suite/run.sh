#!/usr/bin/env bash
# The side-by-side benchmark suite (issue 10), one command:
#   bash benches/suite/run.sh [--quick] [suite.py options, e.g. --stages decode,dbscan --repeat 7]
# 1. a venv with the peers (velodyne-decoder, scikit-learn, Open3D, SciPy, numpy): $BENCH_VENV,
#    default .venv (the test venv); created when absent; missing peers are pip-installed;
#    Open3D's libusb system library is apt-installed when missing and we are root;
# 2. builds fruitcloud in release (the binary, the P7 bench examples, the wheel into the venv);
# 3. generates the inputs (fruitcloud simulate / georef, the project bench scene) in $BENCH_WORK
#    (default /tmp/fruitcloud-bench, reused between runs) and runs fruitcloud and each peer side by
#    side, writing BENCHMARKS.md at the repository root.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
venv="${BENCH_VENV:-$root/.venv}"
work="${BENCH_WORK:-/tmp/fruitcloud-bench}"
target="${CARGO_TARGET_DIR:-$root/target}"

if [ ! -x "$venv/bin/python" ]; then
    echo "== creating venv $venv"
    python3 -m venv "$venv"
fi
py="$venv/bin/python"
if ! "$py" -c 'import numpy, scipy, sklearn, velodyne_decoder, open3d, PIL' 2>/dev/null; then
    echo "== installing peers into $venv"
    "$py" -m pip install --quiet --disable-pip-version-check -r benches/suite/requirements.txt
fi
if ! ldconfig -p | grep -q 'libusb-1.0.so.0'; then
    if [ "$(id -u)" = 0 ]; then
        echo "== apt-get install libusb-1.0-0 (Open3D needs it)"
        (apt-get install -y -qq libusb-1.0-0 || (apt-get update -qq && apt-get install -y -qq libusb-1.0-0)) >/dev/null
    else
        echo "warning: libusb-1.0 missing and not root: Open3D may fail to import" >&2
    fi
fi

if [ ! -x /usr/bin/time ]; then
    echo "== apt-get install time (GNU time measures peak memory)"
    (apt-get install -y -qq time || (apt-get update -qq && apt-get install -y -qq time)) >/dev/null
fi

echo "== building fruitcloud (release) in $target"
cargo build --release --quiet -p fruitcloud
cargo build --release --quiet -p project --example project_bench_scene --example project_bench_run
wheels="$target/bench-wheels"
rm -rf "$wheels"
"$venv/bin/maturin" build --release --quiet -m py/Cargo.toml -o "$wheels"
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheels"/fruitcloud-*.whl

echo "== running the suite (work dir $work)"
exec "$py" benches/suite/suite.py --bin "$target/release/fruitcloud" --examples "$target/release/examples" \
    --python "$py" --work "$work" --out "$root/BENCHMARKS.md" "$@"
