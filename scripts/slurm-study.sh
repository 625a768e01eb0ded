#!/usr/bin/env bash
# Submits a vbspc study as a Slurm job array: task i runs shard i/N into its own folder, and a
# merge job, started only when every task succeeded, joins them into OUT (exactly the files one
# unsharded run writes).
#
#   scripts/slurm-study.sh SPEC.toml OUT N [sbatch options...]
#
# Prints the array's and the merge's job ids. The vbspc binary must be where the nodes can run
# it: VBSPC (default: target/release/vbspc, made absolute).
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 SPEC.toml OUT N [sbatch options...]" >&2
  exit 2
fi
spec=$(realpath "$1")
out=$(realpath -m "$2")
n=$3
shift 3
bin=$(realpath "${VBSPC:-target/release/vbspc}")
[ -x "$bin" ] || { echo "$0: no vbspc binary at $bin (cargo build --release, or set VBSPC)" >&2; exit 2; }
mkdir -p "$out/shards" "$out/logs"
array=$(sbatch --parsable --array="0-$((n - 1))" --job-name=vbspc-study \
  --output="$out/logs/shard-%a.log" "$@" \
  --wrap="'$bin' study '$spec' --shard \$SLURM_ARRAY_TASK_ID/$n --out '$out/shards/'\$SLURM_ARRAY_TASK_ID")
dirs=$(for i in $(seq 0 $((n - 1))); do printf "'%s' " "$out/shards/$i"; done)
merge=$(sbatch --parsable --dependency="afterok:$array" --job-name=vbspc-merge \
  --output="$out/logs/merge.log" "$@" --wrap="'$bin' merge $dirs --out '$out'")
echo "array $array merge $merge"
