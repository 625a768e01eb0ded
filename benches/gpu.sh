#!/usr/bin/env bash
# The GPU benchmark, for a machine with a real GPU: holds GPU == CPU on that adapter (the
# pipeline's gpu_ tests), then times a simulated night (1 h, 1 kHz, -20 dB: about 7 million
# photons) through `vbspc extract --backend gpu`, and a slice of it on both backends for the
# ratio, and an accuracy-against-T study (`study --builtin fig8a`, STUDY_RUNS runs a point,
# default the spec's 100) on both. Prints each extract's `--timings` as it goes, then one
# markdown table of the figures.
#
#   benches/gpu.sh [MINUTES]      MINUTES of night (default 60); SLICE=5 minutes for the ratio
#
# BIN: the vbspc binary (default target/release/vbspc, built with `cargo build --release`
# when BIN is not given). SKIP_TESTS=1 leaves out the equivalence tests (they need cargo and
# the source). The CPU side runs with RAYON_NUM_THREADS=${CPU_THREADS:-2}: the 2-core CPU
# backend the target (>= 20x) is stated against. Everything lands in ${OUT:-target/gpu-bench}.
set -euo pipefail
case ${BIN:-} in */*) BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN") ;; esac
if [ -n "${OUT:-}" ]; then mkdir -p "$OUT" && OUT=$(cd "$OUT" && pwd); fi
cd "$(dirname "$0")/.."
minutes=${1:-60}
slice=${SLICE:-5}
threads=${CPU_THREADS:-2}
out=${OUT:-target/gpu-bench}
mkdir -p "$out"
pairs=1e11 # the night needs windows far beyond the default pair budget
if [ -n "${BIN:-}" ]; then
  bin=$BIN
else
  bin=target/release/vbspc
  cargo build --release --quiet
fi
[ -x "$bin" ] || { echo "gpu.sh: $bin is not an executable" >&2; exit 1; }

"$bin" devices 2>&1 | grep -v XDG_RUNTIME
if [ -z "${SKIP_TESTS:-}" ]; then
  # The equivalence tests on this adapter; CI=true turns a missing adapter into a failure.
  CI=true cargo test --release --quiet --test pipeline gpu_ 2>&1 | grep -E "test result|FAILED|panicked"
fi

now() { date +%s.%N; }
# A / B, to two significant figures below 10 (a software adapter's ratio is hundredths).
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {r = a / b; printf (r >= 10 ? "%.0f" : r >= 1 ? "%.1f" : "%.2g"), r}'; }
# extract BACKEND INPUT LABELS [env...]: runs it, prints its report, sets $wall, $vote_ms, $pairs_voted.
extract() {
  local backend=$1 input=$2 labels=$3
  shift 3
  local t0 log=$labels.log
  t0=$(now)
  env "$@" "$bin" extract "$input" --output "$labels" --backend "$backend" --timings \
    --max-pairs "$pairs" 2>"$log"
  wall=$(awk -v a="$t0" -v b="$(now)" 'BEGIN {printf "%.2f", b - a}')
  vote_ms=$(awk '$1 == "vote" && $2 ~ /^[0-9.]+$/ {print $2}' "$log")
  pairs_voted=$(awk '$1 == "pairs" && $2 == "voted" {print $3}' "$log")
  grep -v XDG_RUNTIME "$log" | sed 's/^/    /'
}
photons() { echo $(($(wc -l <"$1") - 1)); }

echo "== slice: $slice min of the night on both backends"
"$bin" simulate --preset night --duration $((slice * 60)) --output "$out/slice.csv" 2>&1 | grep -v XDG_RUNTIME
extract gpu "$out/slice.csv" "$out/slice.gpu.csv"
gpu_wall=$wall gpu_vote=$vote_ms slice_pairs=$pairs_voted
extract cpu "$out/slice.csv" "$out/slice.cpu.csv" RAYON_NUM_THREADS="$threads"
cpu_wall=$wall cpu_vote=$vote_ms
same=no
cmp -s "$out/slice.gpu.csv" "$out/slice.cpu.csv" && same=yes
echo "    labels GPU == CPU: $same"
echo "    vote stage: cpu ($threads threads) ${cpu_vote} ms, gpu ${gpu_vote} ms: $(ratio "$cpu_vote" "$gpu_vote")x"
echo "    whole process: cpu ${cpu_wall} s, gpu ${gpu_wall} s: $(ratio "$cpu_wall" "$gpu_wall")x"

echo "== study: fig8a on both backends"
study() {
  local backend=$1 dir=$2
  shift 2
  local t0
  t0=$(now)
  rm -rf "$dir"
  env "$@" "$bin" study --builtin fig8a ${STUDY_RUNS:+--runs "$STUDY_RUNS"} --out "$dir" \
    --backend "$backend" --quiet 2>&1 | grep -v XDG_RUNTIME || true
  wall=$(awk -v a="$t0" -v b="$(now)" 'BEGIN {printf "%.2f", b - a}')
}
study gpu "$out/study.gpu"
study_gpu=$wall
study cpu "$out/study.cpu" RAYON_NUM_THREADS="$threads"
study_cpu=$wall
study_same=no
cmp -s "$out/study.gpu/runs.csv" "$out/study.cpu/runs.csv" &&
  cmp -s "$out/study.gpu/summary.csv" "$out/study.cpu/summary.csv" && study_same=yes
study_runs=$(($(wc -l <"$out/study.cpu/runs.csv") - 1))
echo "    $study_runs runs: cpu ${study_cpu} s, gpu ${study_gpu} s: $(ratio "$study_cpu" "$study_gpu")x; files GPU == CPU: $study_same"

echo "== night: $minutes min on the GPU"
"$bin" simulate --preset night --duration $((minutes * 60)) --output "$out/night.csv" 2>&1 | grep -v XDG_RUNTIME
extract gpu "$out/night.csv" "$out/night.gpu.csv"
night_wall=$wall night_vote=$vote_ms night_pairs=$pairs_voted
echo "    wall: $wall s"
score=$("$bin" score "$out/night.csv" "$out/night.gpu.csv")
echo "$score" | sed 's/^/    /'
f1=$(echo "$score" | awk '{for (i = 1; i < NF; i++) if ($i == "F1") print $(i + 1)}' | tail -1)
adapter=$("$bin" devices 2>&1 | grep -v XDG_RUNTIME | head -1)

echo
echo "GPU: $adapter; CPU: $threads threads of $(nproc) cores"
echo
# Mpairs/s of a vote stage: PAIRS over MS.
rate() { awk -v p="$1" -v ms="$2" 'BEGIN {printf "%.0f", p / ms / 1e3}'; }
echo "| run | photons | pairs voted | vote stage CPU | vote stage GPU | Mpairs/s CPU | Mpairs/s GPU | CPU / GPU | whole process CPU | whole process GPU | CPU / GPU | GPU == CPU |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
echo "| night, $slice min | $(photons "$out/slice.csv") | $slice_pairs | ${cpu_vote} ms | ${gpu_vote} ms | $(rate "$slice_pairs" "$cpu_vote") | $(rate "$slice_pairs" "$gpu_vote") | $(ratio "$cpu_vote" "$gpu_vote") | ${cpu_wall} s | ${gpu_wall} s | $(ratio "$cpu_wall" "$gpu_wall") | $same |"
echo "| night, $minutes min (F1 $f1) | $(photons "$out/night.csv") | $night_pairs | - | ${night_vote} ms | - | $(rate "$night_pairs" "$night_vote") | - | - | ${night_wall} s | - | - |"
echo "| study fig8a, $study_runs runs | - | - | - | - | - | - | - | ${study_cpu} s | ${study_gpu} s | $(ratio "$study_cpu" "$study_gpu") | $study_same |"
