#!/usr/bin/env bash
# A synthetic kHz night written as CRD and batched: PASSES (default 91, about 10^8 records) LEO
# passes of 10 minutes from benches/crd-night.toml, simulated into a scratch folder (about 55 B a
# record on disk), then `vbspc batch` on the CPU backend. Prints records, passes, batch seconds and
# batch's peak RSS, and the worst agreement with the simulator's flags (the truth).
# Usage: benches/crd_night.sh [PASSES]
set -euo pipefail
cd "$(dirname "$0")/.."
passes=${1:-91}
cargo build --release -q
B=$PWD/target/release/vbspc
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
$B simulate --scenario benches/crd-night.toml --passes "$passes" -o "$tmp/night.frd"
start=$(date +%s.%N)
/usr/bin/time -f "%M" -o "$tmp/rss" $B batch "$tmp/night.frd" --out "$tmp/out" --backend cpu >/dev/null 2>"$tmp/err"
end=$(date +%s.%N)
python3 - "$tmp" "$start" "$end" <<'PY'
import csv, sys
d, start, end = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
rows = list(csv.DictReader(open(f"{d}/out/summary.csv")))
records = sum(int(r["photons"]) for r in rows)
rss = int(open(f"{d}/rss").read().split()[-1])
worst = min(float(r["agreement_f1"]) for r in rows)
print(f"{records} records in {len(rows)} passes, batch {end-start:.0f} s "
      f"({records/(end-start):.0f} records/s), peak RSS {rss/1024:.0f} MiB, "
      f"worst pass agreement with the truth {worst:.3f}")
PY
