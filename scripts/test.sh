#!/usr/bin/env bash
# Runs every test of fruitcloud on a fresh machine: installs the system packages and the Python
# venv the tests need, builds the wheel with maturin, then runs lint, `cargo test --workspace`,
# `pytest py/tests` and the fuzz smoke run (scripts/fuzz-smoke.sh: every cargo-fuzz target for
# FUZZ_SECONDS, default 5, from its seeds). Exits non-zero when anything fails, when no test ran
# or when a fuzz target crashes, hangs or runs out of memory.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export FRUITCLOUD_REQUIRE_PEERS=1
export FRUITCLOUD_PYTHON="$root/.venv/bin/python"
log_dir="$root/target/test-logs"
mkdir -p "$log_dir"

echo "== system packages"
bash scripts/install-system-deps.sh
echo "== python venv"
bash scripts/setup-venv.sh

echo "== lint"
cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings

echo "== cargo test --workspace"
cargo test --workspace 2>&1 | tee "$log_dir/cargo-test.log"
cargo_passed=$(grep -Eo 'test result: ok\. [0-9]+ passed' "$log_dir/cargo-test.log" | awk '{s+=$4} END {print s+0}')

echo "== wheel"
rm -rf target/wheels
"$root/.venv/bin/maturin" build --release --quiet -m py/Cargo.toml -o target/wheels
"$root/.venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/fruitcloud-*.whl

echo "== pytest"
set +e
(cd "$root/py" && "$root/.venv/bin/python" -m pytest -q tests 2>&1 | tee "$log_dir/pytest.log"; exit "${PIPESTATUS[0]}")
py_rc=$?
set -e
if [ "$py_rc" -eq 5 ]; then
    echo "pytest collected no test" >&2
    exit 1
elif [ "$py_rc" -ne 0 ]; then
    exit "$py_rc"
fi
py_passed=$(grep -Eo '[0-9]+ passed' "$log_dir/pytest.log" | tail -1 | awk '{print $1+0}')
if [ "${cargo_passed:-0}" -eq 0 ] || [ "${py_passed:-0}" -eq 0 ]; then
    echo "no test ran (cargo: ${cargo_passed:-0}, pytest: ${py_passed:-0})" >&2
    exit 1
fi

echo "== fuzz smoke"
bash scripts/fuzz-smoke.sh 2>&1 | tee "$log_dir/fuzz-smoke.log"
fuzz_summary=$(grep -E '^fuzz smoke: ' "$log_dir/fuzz-smoke.log" | tail -1)
if [ -z "$fuzz_summary" ]; then
    echo "the fuzz smoke run printed no summary" >&2
    exit 1
fi
echo "all tests passed: cargo ${cargo_passed}, pytest ${py_passed}; ${fuzz_summary}"
