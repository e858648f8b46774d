#!/usr/bin/env bash
# Runs the whole test suite several times in a row while a CPU hog
# (`yes > /dev/null`) keeps one core busy: the realtime tests must keep
# their margins on a shared machine, not only on an idle one.
#
#   tools/suite-under-load.sh        three passes
#   tools/suite-under-load.sh 5      five passes
#   HOGS=0 tools/suite-under-load.sh the same passes without a hog
#
# The suite is built once first (not timed, no hog). Each pass prints its
# wall time and cargo's test counts; its full output is kept in
# target/suite-under-load/pass-N.log. Exits 1 at the first failed pass
# (the hog is stopped on every exit, Ctrl-C included).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
passes="${1:-3}"
hogs="${HOGS:-1}"
logs="$root/target/suite-under-load"
mkdir -p "$logs"
cd "$root"

hog_pids=()
stop_hogs() {
    for p in "${hog_pids[@]+"${hog_pids[@]}"}"; do
        kill "$p" 2>/dev/null || true
    done
    hog_pids=()
}
trap stop_hogs EXIT
trap 'stop_hogs; exit 130' INT TERM

echo "building the suite"
cargo test --workspace --no-run --quiet

for i in $(seq 1 "$hogs"); do
    yes > /dev/null &
    hog_pids+=("$!")
done
echo "$hogs CPU hog(s) running: ${hog_pids[*]-none}"

for n in $(seq 1 "$passes"); do
    log="$logs/pass-$n.log"
    start=$(date +%s)
    if cargo test --workspace > "$log" 2>&1; then
        status=passed
    else
        status=FAILED
    fi
    took=$(( $(date +%s) - start ))
    counts=$(grep -E '^test result:' "$log" \
        | awk '{p += $4; f += $6; i += $8} END {printf "%d passed, %d failed, %d ignored", p, f, i}')
    echo "pass $n: $status in ${took} s ($counts); log $log"
    if [ "$status" = FAILED ]; then
        grep -E '^(test .* FAILED|---- )|panicked' "$log" | head -20
        exit 1
    fi
done
echo "all $passes passes passed with $hogs hog(s)"
