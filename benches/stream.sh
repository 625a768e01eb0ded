#!/usr/bin/env bash
# A photon table of about GB gigabytes (default 1), generated on the fly and never stored,
# streamed through `vbspc extract - -o -` (CPU backend, default blocks unless the extra flags
# say `--block-photons N`): prints one markdown table row (with its header unless HEADER=0) of
# the bytes and photons streamed, the blocks, the seconds, and extract's peak RSS. The night
# scene (1 kHz, -20 dB, about 2 photons a pulse, 32 B a row) is simulated as long as GB needs;
# the simulator holds it all (its memory is not extract's), the labelled rows go to wc.
# Usage: benches/stream.sh [GB] [extra extract flags...]
#   BIN: the vbspc binary (default target/release/vbspc, built with cargo only if absent).
# Needs /usr/bin/time (GNU time) and python3.
set -euo pipefail
case ${BIN:-} in */*) BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN") ;; esac
cd "$(dirname "$0")/.."
gb=${1:-1}
shift || true
B=${BIN:-target/release/vbspc}
if [ -z "${BIN:-}" ] && [ ! -x "$B" ]; then cargo build --release -q; fi
[ -x "$B" ] || { echo "stream.sh: $B is not an executable" >&2; exit 1; }
secs=$(python3 -c "print(max(1, round($gb * 1e9 / (2020 * 32))))")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
start=$(date +%s.%N)
"$B" simulate --preset night --duration "$secs" -o - 2>/dev/null |
  tee >(wc -c >"$tmp/bytes") |
  /usr/bin/time -f "%M" -o "$tmp/rss" "$B" extract - -o - --backend cpu "$@" 2>"$tmp/err" |
  wc -l >"$tmp/rows"
end=$(date +%s.%N)
sleep 1 # let the byte counter finish
python3 - "$tmp" "$start" "$end" "$secs" "${HEADER:-1}" "$@" <<'PY'
import sys
d, start, end, secs, header = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4], sys.argv[5]
flags = sys.argv[6:]
block = 1 << 20
for i, f in enumerate(flags):
    if f == "--block-photons" and i + 1 < len(flags):
        block = int(flags[i + 1])
    elif f.startswith("--block-photons="):
        block = int(f.split("=", 1)[1])
b = int(open(f"{d}/bytes").read())
rows = int(open(f"{d}/rows").read()) - 1
rss = int(open(f"{d}/rss").read().split()[-1])  # KiB
blocks = sum(1 for l in open(f"{d}/err") if " signal photons" in l)
if header == "1":
    print("| input on stdin | photons | block (photons) | blocks | seconds | photons/s | extract peak RSS | per photon of a block |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
print(f"| {b/1e9:.3f} GB ({secs} s of night) | {rows:,} | {block:,} | {blocks} | {end-start:.1f} "
      f"| {rows/(end-start):,.0f} | {rss/1024:.0f} MiB | {rss*1024/min(rows, block):.0f} B |".replace(",", " "))
PY
