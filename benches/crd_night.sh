#!/usr/bin/env bash
# A synthetic kHz night written as CRD and batched: PASSES (default 91, about 10^8 records) LEO
# passes of 10 minutes from benches/crd-night.toml, simulated into a scratch folder (about 55 B a
# record on disk), then `vbspc batch` on the CPU backend. Prints a markdown table (with its header
# unless HEADER=0) of the records, passes, batch seconds and records a second, batch's peak RSS,
# and the worst agreement with the simulator's flags (the truth). About two minutes a pass on
# two cores.
# Usage: benches/crd_night.sh [PASSES]
#   SIM_ARGS: the scene instead (default "--scenario benches/crd-night.toml"), e.g.
#   SIM_ARGS="--preset night --duration 60" for minute-long passes of the night preset.
#   BIN: the vbspc binary (default target/release/vbspc, built with cargo only if absent).
# Needs /usr/bin/time (GNU time) and python3.
set -euo pipefail
case ${BIN:-} in */*) BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN") ;; esac
cd "$(dirname "$0")/.."
passes=${1:-91}
B=${BIN:-target/release/vbspc}
if [ -z "${BIN:-}" ] && [ ! -x "$B" ]; then cargo build --release -q; fi
[ -x "$B" ] || { echo "crd_night.sh: $B is not an executable" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck disable=SC2086 # SIM_ARGS is a list of flags
"$B" simulate ${SIM_ARGS:---scenario benches/crd-night.toml} --passes "$passes" -o "$tmp/night.frd" \
  >/dev/null 2>"$tmp/sim.err" || { cat "$tmp/sim.err" >&2; exit 1; }
start=$(date +%s.%N)
/usr/bin/time -f "%M" -o "$tmp/rss" "$B" batch "$tmp/night.frd" --out "$tmp/out" --backend cpu >/dev/null 2>"$tmp/err"
end=$(date +%s.%N)
python3 - "$tmp" "$start" "$end" "${HEADER:-1}" <<'PY'
import csv, sys
d, start, end, header = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
rows = list(csv.DictReader(open(f"{d}/out/summary.csv")))
records = sum(int(r["photons"]) for r in rows)
rss = int(open(f"{d}/rss").read().split()[-1])  # KiB
worst = min(float(r["agreement_f1"]) for r in rows)
if header == "1":
    print("| passes | records | batch seconds | records/s | batch peak RSS | worst pass agreement with the truth |")
    print("|---:|---:|---:|---:|---:|---:|")
print(f"| {len(rows)} | {records:,} | {end-start:.1f} | {records/(end-start):,.0f} | {rss/1024:.0f} MiB | {worst:.3f} |".replace(",", " "))
PY
