#!/usr/bin/env bash
# The criterion benches as markdown: runs `cargo bench --bench BENCH [-- FILTER]` (BENCH: vote or
# extract; default vote), then prints one table of every benchmark it ran, from criterion's
# own results (target/criterion/*/new/): the median time with its 95 % interval, the throughput
# (Mpairs/s for `vote`, photons/s for `extract`), and, where the group has one, the ratio to
# its plain single-threaded loop.
# Usage: benches/criterion.sh [BENCH] [FILTER]
#   NO_RUN=1 prints the results criterion already holds, without running cargo.
#   WGPU_ADAPTER_NAME=none leaves out the GPU rows (e.g. lavapipe, software Vulkan).
# Unlike the other scripts it builds (cargo bench compiles the crate in release mode): on two
# cores that is minutes, and the vote bench about a minute more, the extract bench ten or more.
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:-vote}
filter=${2:-}
dir=${CARGO_TARGET_DIR:-target}/criterion
if [ -z "${NO_RUN:-}" ]; then
  start=$(date +%s)
  if [ -n "$filter" ]; then
    cargo bench --bench "$bench" -- "$filter" >&2
  else
    cargo bench --bench "$bench" >&2
  fi
  # Only what this run wrote (criterion keeps every earlier result beside it).
  since=$start
else
  since=0
fi
python3 - "$dir" "$bench" "$since" <<'PY'
import json, os, sys
root, bench, since = sys.argv[1], sys.argv[2], float(sys.argv[3])
rows = []
for d, _, files in os.walk(root):
    if os.path.basename(d) != "new" or "estimates.json" not in files or "benchmark.json" not in files:
        continue
    if os.path.getmtime(os.path.join(d, "estimates.json")) < since:
        continue
    b = json.load(open(os.path.join(d, "benchmark.json")))
    group = b["group_id"]
    if (bench == "vote") != (group == "vote"):
        continue
    e = json.load(open(os.path.join(d, "estimates.json")))["median"]
    name = b.get("function_id") or ""
    if b.get("value_str"):
        name = f"{name} {b['value_str']}".strip()
    elements = (b.get("throughput") or {}).get("Elements")
    rows.append((group, name, e["point_estimate"], e["confidence_interval"]["lower_bound"],
                 e["confidence_interval"]["upper_bound"], elements))
def t(ns):
    for unit, f in (("s", 1e9), ("ms", 1e6), ("µs", 1e3)):
        if ns >= f:
            return f"{ns / f:.3g} {unit}"
    return f"{ns:.3g} ns"
unit = "Mpairs/s" if bench == "vote" else "photons/s"
plain = {g: m for g, n, m, *_ in rows if n.startswith("plain")}
print(f"| group | benchmark | median (95 % interval) | {unit} |" + (" vs plain loop |" if plain else ""))
print("|---|---|---:|---:|" + ("---:|" if plain else ""))
for g, n, m, lo, hi, el in sorted(rows, key=lambda r: (r[0], r[5] or 0, not r[1].startswith("plain"), r[1])):
    thr = "-" if not el else (f"{el / m * 1e3:.1f}" if bench == "vote" else f"{el / m * 1e9:,.0f}".replace(",", " "))
    ratio = (f" {plain[g] / m:.1f} |" if g in plain else " - |") if plain else ""
    print(f"| `{g}` | {n} | {t(m)} ({t(lo)} to {t(hi)}) | {thr} |" + ratio)
if not rows:
    print(f"| (no results under {root}: run benches/criterion.sh {bench}) | | | |")
PY
