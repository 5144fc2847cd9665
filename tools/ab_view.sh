#!/bin/bash
# Paired A/B timing of the window's frames on a noisy machine: runs
#   probelight view --frames 20 --orbit 5 --json --no-ui --vsync off
# with binary A and binary B in turn, ROUNDS times (after one warm-up run of each: the first
# run of a binary or shader directory is slow), and prints per round the median GPU frame and
# light-batch time of frames 4-20, then the median over rounds of B / A.
#
#   tools/ab_view.sh ROUNDS BIN_A BIN_B [SHADERS_A SHADERS_B]
#
# SHADERS_A / SHADERS_B: shader directories for PROBELIGHT_SHADER_DIR (`-`: the built-in
# shaders), to compare shader variants with one binary. Extra view options: VIEWARGS="...".
# Runs under xvfb-run; validation off.
set -euo pipefail
if [ $# -lt 3 ]; then
    sed -n '2,12p' "$0"
    exit 2
fi
rounds=$1
bin_a=$2
bin_b=$3
shaders_a=${4:--}
shaders_b=${5:--}
json=$(mktemp)
rows=$(mktemp)
trap 'rm -f "$json" "$rows"' EXIT

# Median GPU frame and light-batch milliseconds of one view run of binary $1, shaders $2.
one_run() {
    local run=(env)
    if [ "$2" != "-" ]; then
        run=(env PROBELIGHT_SHADER_DIR="$2")
    fi
    # shellcheck disable=SC2086
    "${run[@]}" PROBELIGHT_VALIDATION=0 RUST_LOG=error xvfb-run -a "$1" view --frames 20 \
        --orbit 5 --json --no-ui --vsync off ${VIEWARGS:-} > "$json"
    python3 - "$json" <<'PY'
import json, statistics, sys
frames = json.load(open(sys.argv[1]))["frames"][3:]
gpu = statistics.median(f["gpu_ms"] for f in frames)
batch = statistics.median(
    sum(p["gpu_ms"] for p in f["passes"] if p["name"].startswith("light_batch"))
    for f in frames)
print(f"{gpu:.2f} {batch:.2f}")
PY
}

one_run "$bin_a" "$shaders_a" > /dev/null
one_run "$bin_b" "$shaders_b" > /dev/null
for round in $(seq "$rounds"); do
    a=$(one_run "$bin_a" "$shaders_a")
    b=$(one_run "$bin_b" "$shaders_b")
    echo "$a $b" >> "$rows"
    echo "round $round: A gpu, light batch $a ms; B $b ms"
done
python3 - "$rows" <<'PY'
import statistics, sys
rows = [list(map(float, line.split())) for line in open(sys.argv[1]) if line.strip()]
gpu = statistics.median(r[2] / r[0] for r in rows)
batch = statistics.median(r[3] / r[1] for r in rows)
print(f"median over {len(rows)} rounds of B / A: GPU frame {gpu:.3f}, light batch {batch:.3f}")
PY
