#!/usr/bin/env bash
# The GPU benchmark, for a machine with a real GPU: builds, holds GPU == CPU on that adapter,
# then times a simulated night (1 h, 1 kHz, -20 dB: about 7 million photons) through
# `vbspc extract --backend gpu`, and a slice of it on both backends for the ratio.
#
#   benches/gpu.sh [MINUTES]      MINUTES of night (default 60); SLICE=5 minutes for the ratio
#
# The CPU side runs with RAYON_NUM_THREADS=${CPU_THREADS:-2}: the 2-core CPU backend the
# target (>= 20x) is stated against. Everything lands in ${OUT:-target/gpu-bench}.
set -euo pipefail
minutes=${1:-60}
slice=${SLICE:-5}
threads=${CPU_THREADS:-2}
out=${OUT:-target/gpu-bench}
mkdir -p "$out"
bin=target/release/vbspc
pairs=1e11 # the night needs windows far beyond the default pair budget

cargo build --release --quiet
"$bin" devices 2>&1 | grep -v XDG_RUNTIME
# The equivalence tests on this adapter; CI=true turns a missing adapter into a failure.
CI=true cargo test --release --quiet --test pipeline gpu_ 2>&1 | grep -E "test result|FAILED|panicked"

now() { date +%s.%N; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.1f", a / b}'; }
# extract BACKEND INPUT LABELS [env...]: runs it, prints its report, sets $wall and $vote_ms.
extract() {
  local backend=$1 input=$2 labels=$3
  shift 3
  local t0 log=$labels.log
  t0=$(now)
  env "$@" "$bin" extract "$input" --output "$labels" --backend "$backend" --timings \
    --max-pairs "$pairs" 2>"$log"
  wall=$(awk -v a="$t0" -v b="$(now)" 'BEGIN {printf "%.2f", b - a}')
  vote_ms=$(awk '$1 == "vote" && $2 ~ /^[0-9.]+$/ {print $2}' "$log")
  grep -v XDG_RUNTIME "$log" | sed 's/^/    /'
}

echo "== slice: $slice min of the night on both backends"
"$bin" simulate --preset night --duration $((slice * 60)) --output "$out/slice.csv" 2>&1 | grep -v XDG_RUNTIME
extract gpu "$out/slice.csv" "$out/slice.gpu.csv"
gpu_wall=$wall gpu_vote=$vote_ms
extract cpu "$out/slice.csv" "$out/slice.cpu.csv" RAYON_NUM_THREADS="$threads"
cpu_wall=$wall cpu_vote=$vote_ms
cmp "$out/slice.gpu.csv" "$out/slice.cpu.csv" && echo "    labels: GPU == CPU"
echo "    vote stage: cpu ($threads threads) ${cpu_vote} ms, gpu ${gpu_vote} ms: $(ratio "$cpu_vote" "$gpu_vote")x"
echo "    whole process: cpu ${cpu_wall} s, gpu ${gpu_wall} s: $(ratio "$cpu_wall" "$gpu_wall")x"

echo "== night: $minutes min on the GPU"
"$bin" simulate --preset night --duration $((minutes * 60)) --output "$out/night.csv" 2>&1 | grep -v XDG_RUNTIME
extract gpu "$out/night.csv" "$out/night.gpu.csv"
echo "    wall: $wall s"
"$bin" score "$out/night.csv" "$out/night.gpu.csv" | sed 's/^/    /'
