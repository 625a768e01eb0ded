#!/usr/bin/env bash
# benches/normal_points.sh [BIN]: our normal points of the bundled CRD files against the
# stations' own for the same passes (data/npt/), as the markdown table of docs/performance.md.
#
# Each station normal point of at least 3 returns is matched with ours of the same bin. Where
# both chose the same epoch the one-way range difference is taken directly; where the epochs
# differ (the bins' membership differs by a return) it is not compared, and counted. BIN
# defaults to target/release/vbspc (built if absent). Needs python3 (standard library only).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin=${1:-${BIN:-$root/target/release/vbspc}}
[ -x "$bin" ] || (cd "$root" && cargo build --release --quiet)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for npt in "$root"/data/npt/*.npt; do
  name=$(basename "$npt" .npt)
  "$bin" extract "$root/data/crd/$name.frd" -o "$tmp/$name.csv" --np-out "$tmp/$name.npt" \
    --backend cpu -q
done
python3 - "$root/data/npt" "$tmp" <<'PY'
import os, sys
C = 299792458.0
station_dir, ours_dir = sys.argv[1:3]

def records(path):
    out = []
    for line in open(path, errors="replace"):
        t = line.split()
        if t and t[0] == "11":
            out.append((float(t[1]), float(t[2]), float(t[5]), int(t[6]), float(t[7])))
    return out

def median(v):
    v = sorted(v)
    n = len(v)
    return float("nan") if n == 0 else (v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]))

print("| pass | station NPs | matched | same epoch | median abs diff (mm) | max abs diff, n >= 20 (mm) | count ratio | RMS ratio |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for f in sorted(os.listdir(station_dir)):
    st = [r for r in records(os.path.join(station_dir, f)) if r[3] >= 3]
    ours = records(os.path.join(ours_dir, f))
    matched, same, diffs, big, count, rms = 0, 0, [], [], [], []
    for ep, tof, win, n, rps in st:
        cand = [o for o in ours if int(o[0] // win) == int(ep // win)]
        if not cand:
            continue
        o = min(cand, key=lambda o: abs(o[0] - ep))
        matched += 1
        count.append(o[3] / n)
        rms.append(o[4] / rps)
        if abs(o[0] - ep) < 1e-6:
            same += 1
            d = abs(o[1] - tof) * C / 2 * 1e3
            diffs.append(d)
            if n >= 20:
                big.append(d)
    print(f"| {f[:-4]} | {len(st)} | {matched} | {same} | {median(diffs):.2f} | "
          f"{max(big) if big else float('nan'):.2f} | {median(count):.3f} | {median(rms):.3f} |")
PY
