#!/usr/bin/env bash
# Submits a vbspc batch of a whole archive as a Slurm job array: task i runs the passes of shard
# i/N (by file and pass) into its own folder, and a merge job, started only when every task
# succeeded, joins them into OUT (exactly the files one unsharded run writes, but for the wall
# times: times.csv and *.seconds).
#
#   scripts/slurm-batch.sh OUT N INPUT... [-- sbatch options...]
#
# INPUT: CRD files or folders (searched recursively). Prints the array's and the merge's job
# ids. The vbspc binary must be where the nodes can run it: VBSPC (default:
# target/release/vbspc, made absolute). Extra `vbspc batch` options go in VBSPC_ARGS.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 OUT N INPUT... [-- sbatch options...]" >&2
  exit 2
fi
out=$(realpath -m "$1")
n=$2
shift 2
inputs=()
while [ $# -gt 0 ] && [ "$1" != -- ]; do
  inputs+=("'$(realpath "$1")'")
  shift
done
[ "${1:-}" = -- ] && shift
bin=$(realpath "${VBSPC:-target/release/vbspc}")
[ -x "$bin" ] || { echo "$0: no vbspc binary at $bin (cargo build --release, or set VBSPC)" >&2; exit 2; }
mkdir -p "$out/shards" "$out/logs"
array=$(sbatch --parsable --array="0-$((n - 1))" --job-name=vbspc-batch \
  --output="$out/logs/shard-%a.log" "$@" \
  --wrap="'$bin' -q batch ${inputs[*]} ${VBSPC_ARGS:-} --shard \$SLURM_ARRAY_TASK_ID/$n -o '$out/shards/'\$SLURM_ARRAY_TASK_ID")
dirs=$(for i in $(seq 0 $((n - 1))); do printf "'%s' " "$out/shards/$i"; done)
merge=$(sbatch --parsable --dependency="afterok:$array" --job-name=vbspc-merge \
  --output="$out/logs/merge.log" "$@" --wrap="'$bin' merge $dirs -o '$out'")
echo "array $array merge $merge"
