#!/usr/bin/env bash
# A photon table of about GB gigabytes (default 1), generated on the fly and never stored,
# streamed through `vbspc extract - -o -` (default blocks, CPU backend): prints the bytes and
# photons streamed, the seconds, and extract's peak RSS. The night scene (1 kHz, -20 dB, about
# 2 photons a pulse, 32 B a row) is simulated as long as GB needs; the simulator holds it all
# (its memory is not extract's), the labelled rows go to wc.
# Usage: benches/stream.sh [GB] [extra extract flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
gb=${1:-1}
shift || true
cargo build --release -q
B=target/release/vbspc
secs=$(python3 -c "print(round($gb * 1e9 / (2020 * 32)))")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
start=$(date +%s.%N)
$B simulate --preset night --duration "$secs" -o - 2>/dev/null |
  tee >(wc -c >"$tmp/bytes") |
  /usr/bin/time -f "%M" -o "$tmp/rss" $B extract - -o - --backend cpu "$@" 2>"$tmp/err" |
  wc -l >"$tmp/rows"
end=$(date +%s.%N)
sleep 1 # let the byte counter finish
python3 - "$tmp" "$start" "$end" "$secs" <<'PY'
import sys
d, start, end, secs = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
b = int(open(f"{d}/bytes").read())
rows = int(open(f"{d}/rows").read()) - 1
rss = int(open(f"{d}/rss").read().split()[-1])
blocks = sum(1 for l in open(f"{d}/err") if " signal photons" in l)
print(f"{b/1e9:.3f} GB, {rows} photons ({secs} s of night), {blocks} blocks, "
      f"{end-start:.0f} s, extract peak RSS {rss/1024:.0f} MiB ({rss*1024/rows:.1f} B/photon of the input)")
PY
