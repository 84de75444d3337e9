#!/usr/bin/env bash
# Fuzz smoke run (CI): builds the cargo-fuzz targets of fuzz/ (nightly; installs cargo-fuzz when
# missing), writes the seed corpora with our own writers (the `make_seeds` binary), then runs
# every target for FUZZ_SECONDS (default 5) from its seeds. Fails on any crash, hang (timeout) or
# out-of-memory; libFuzzer leaves the failing input in fuzz/artifacts/<target>/.
#
#   scripts/fuzz-smoke.sh                 # every target, 5 s each
#   FUZZ_SECONDS=300 scripts/fuzz-smoke.sh cloud_ply capture_pcap   # longer runs of some targets
#   FUZZ_SECONDS=600 FUZZ_RUNS=10000000 nice -n 19 scripts/fuzz-smoke.sh   # long runs (see
#                                         # fuzz/regressions/README.md): 10M executions or 600 s
#
# Environment: FUZZ_SECONDS, FUZZ_TARGET_DIR (cargo target dir, default fuzz/target),
# FUZZ_CORPUS (default fuzz/corpus), FUZZ_RSS_MB (default 2048), FUZZ_TIMEOUT_S (per input,
# default 10), FUZZ_RUNS (stop a target after that many executions too; default: time only).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
seconds="${FUZZ_SECONDS:-5}"
target_dir="${FUZZ_TARGET_DIR:-$root/fuzz/target}"
corpus="${FUZZ_CORPUS:-$root/fuzz/corpus}"
rss_mb="${FUZZ_RSS_MB:-2048}"
timeout_s="${FUZZ_TIMEOUT_S:-10}"
runs=()
if [ -n "${FUZZ_RUNS:-}" ]; then
    runs=(-runs="$FUZZ_RUNS")
fi

if ! rustup toolchain list | grep -q '^nightly'; then
    rustup toolchain install nightly --profile minimal
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi

# Without a sanitizer: our crates are safe Rust, so out-of-bounds reads are panics already, and
# the uninstrumented allocator keeps throughput up on small CI machines. Debug assertions (overflow
# checks) stay on, as cargo-fuzz builds by default.
echo "== fuzz: build"
t_build=$SECONDS
cargo +nightly fuzz build -s none --target-dir "$target_dir"
t_build=$((SECONDS - t_build))
bin_dir="$target_dir/x86_64-unknown-linux-gnu/release"

echo "== fuzz: seeds"
mkdir -p "$corpus"
FRUITCLOUD_SEED_DIR="$corpus" "$bin_dir/make_seeds"

targets=("$@")
if [ "${#targets[@]}" -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list | grep -v '^make_seeds$')
fi

# One final statistic of the current target's log (-print_final_stats).
logstat() { awk -v k="stat::$1:" '$1 == k {print $2; exit}' "$log"; }

failed=()
t_runs=$SECONDS
for t in "${targets[@]}"; do
    mkdir -p "$corpus/$t" "$root/fuzz/artifacts/$t"
    log="$target_dir/fuzz-$t.log"
    echo "== fuzz: $t (${seconds}s)"
    t0=$SECONDS
    if "$bin_dir/$t" "$corpus/$t" "${runs[@]}" \
        -max_total_time="$seconds" -rss_limit_mb="$rss_mb" -timeout="$timeout_s" \
        -max_len=262144 -print_final_stats=1 \
        -artifact_prefix="$root/fuzz/artifacts/$t/" >"$log" 2>&1; then
        echo "   $(logstat number_of_executed_units) executions in $((SECONDS - t0)) s" \
            "($(logstat average_exec_per_sec) exec/s), peak RSS $(logstat peak_rss_mb) MB," \
            "corpus $(find "$corpus/$t" -type f | wc -l) entries"
    else
        echo "FAILED: $t (log: $log)"
        tail -40 "$log"
        failed+=("$t")
    fi
done
if [ "${#failed[@]}" -gt 0 ]; then
    echo "fuzz targets failed: ${failed[*]}" >&2
    exit 1
fi
echo "fuzz smoke: ${#targets[@]} targets ran ${seconds}s each without a crash (build ${t_build} s, runs $((SECONDS - t_runs)) s)"
