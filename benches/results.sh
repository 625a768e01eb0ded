#!/usr/bin/env bash
# benches/results.sh [BIN]: the README's results table, reproducible.
#
# Simulates the crate's presets with fixed seeds, extracts each on the CPU backend, scores the
# labels against the simulated truth, and extracts the bundled ILRS CRD files (data/crd/*.frd),
# scoring those labels against the station's own filter flags. Prints one markdown table on
# standard output (the host and binary on standard error).
#
# BIN defaults to target/release/vbspc, built with `cargo build --release` only if it is absent.
# SEEDS (default "1 2 3") sets the seeds of every preset; the whole run takes about a minute on
# two cores (m30db, about 150 000 photons, costs seconds a run). Needs bash, awk and python3
# (standard library only).
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
if [ $# -ge 1 ]; then
  bin="$1"
else
  bin="$root/target/release/vbspc"
  if [ ! -x "$bin" ]; then
    (cd "$root" && cargo build --release --quiet)
  fi
fi
[ -x "$bin" ] || { echo "results.sh: $bin is not an executable" >&2; exit 1; }
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"

seeds="${SEEDS:-1 2 3}"
presets="table1 headline m30db straight cubic two three leo geo noise"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"

# Seconds since the epoch, to the microsecond.
now() {
  if [ -n "${EPOCHREALTIME:-}" ]; then echo "$EPOCHREALTIME"; else date +%s.%N; fi
}

# Length of a JSON file's list at a path of keys (python3, standard library).
json_len() {
  python3 -c 'import json,sys
v=json.load(open(sys.argv[1]))
for k in sys.argv[2:]: v=v[k]
print(len(v))' "$@"
}

# One line per simulated run: preset seed photons found true recall precision f1 rms oracle wall
runs="$work/runs.tsv"
: >"$runs"
for p in $presets; do
  for s in $seeds; do
    "$bin" simulate --preset "$p" --seed "$s" -o photons.csv --truth truth.json 2>/dev/null
    t0="$(now)"
    "$bin" extract photons.csv -o labels.csv --trajectories traj.json --backend cpu 2>extract.log ||
    { cat extract.log >&2; exit 1; }
    t1="$(now)"
    "$bin" score photons.csv labels.csv --truth truth.json --trajectories traj.json >score.txt
    # photons N  signal S  recall R  precision P  accuracy A  F1 F
    # trajectory RMS error X mm (least squares on the true signal photons: Y mm)
    score="$(awk '
      /^photons / { for (i = 1; i < NF; i++) v[$i] = $(i + 1) }
      /^trajectory RMS error/ { rms = $4; oracle = $(NF - 1) }
      END { printf "%s %s %s %s %s %s", v["photons"], v["recall"], v["precision"], v["F1"],
            (rms == "" ? "-" : rms), (oracle == "" ? "-" : oracle) }' score.txt)"
    read -r photons recall precision f1 rms oracle <<<"$score"
    found="$(json_len traj.json targets)"
    true_n="$(json_len truth.json scenario targets)"
    wall="$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')"
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$p" "$s" "$photons" "$found" \
      "$true_n" "$recall" "$precision" "$f1" "$rms" "$oracle" "$wall" >>"$runs"
  done
done

# One line per CRD file: name passes records flagged tp fp fn found wall
# Agreement with the station's filter flags over the records it flagged (1 noise, 2 signal);
# ours = target > 0. Columns of LABELS.csv for CRD input: t,range,station_flag,line,target,
# then the pass: pass,station,object,start.
crd="$work/crd.tsv"
: >"$crd"
for f in "$root"/data/crd/*.frd; do
  t0="$(now)"
  "$bin" extract "$f" -o labels.csv --trajectories traj.json --backend cpu 2>extract.log ||
    { cat extract.log >&2; exit 1; }
  t1="$(now)"
  passes="$(grep -c ' photons, ' extract.log || true)"
  found="$(json_len traj.json targets)"
  counts="$(awk -F, '
    NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    { n++; flag = $c["station_flag"]; ours = ($c["target"] > 0) }
    flag == 1 || flag == 2 { k++; sig = (flag == 2)
      if (sig && ours) tp++; else if (ours) fp++; else if (sig) fn++ }
    END { printf "%d %d %d %d %d", n, k, tp, fp, fn }' labels.csv)"
  wall="$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')"
  printf '%s\t%s\t%s\t%s\t%s\n' "$(basename "$f")" "$passes" "$counts" "$found" "$wall" >>"$crd"
done

python3 - "$runs" "$crd" <<'EOF'
import math, sys
from collections import OrderedDict

def num(x):
    return float("nan") if x in ("-", "") else float(x)

scenes = OrderedDict()
for line in open(sys.argv[1]):
    p, s, n, found, true_n, r, pr, f1, rms, orc, wall = line.rstrip("\n").split("\t")
    scenes.setdefault(p, []).append(dict(seed=int(s), n=int(n), found=int(found),
        true=int(true_n), r=num(r), p=num(pr), f1=num(f1), rms=num(rms), orc=num(orc),
        wall=float(wall)))

def mean(v):
    return sum(v) / len(v)

def seeds(runs):
    s = [r["seed"] for r in runs]
    if len(s) > 1 and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}-{s[-1]}"
    return ",".join(map(str, s))

def mm(v):
    v = [x for x in v if not math.isnan(x)]
    if not v:
        return "-"
    if any(math.isinf(x) for x in v):
        return "missed"
    return f"{mean(v):.2f}"

rows = []
for p, runs in scenes.items():
    photons = f"{round(mean([r['n'] for r in runs]))}"
    wall = f"{mean([r['wall'] for r in runs]):.2f}"
    if all(r["true"] == 0 for r in runs):
        false = [r["found"] for r in runs]
        targets = "no target" if sum(false) == 0 else f"{sum(false)} false target(s)"
        rows.append([p, seeds(runs), photons, targets, "-", "-", "-", "-", "-", wall])
        continue
    found = sum(r["found"] for r in runs)
    true_n = sum(r["true"] for r in runs)
    f1 = [r["f1"] for r in runs]
    f1s = f"{mean(f1):.3f}" + (f" ({min(f1):.3f})" if len(f1) > 1 else "")
    rows.append([p, seeds(runs), photons, f"{found}/{true_n}",
        f"{mean([r['r'] for r in runs]):.3f}", f"{mean([r['p'] for r in runs]):.3f}", f1s,
        mm([r["rms"] for r in runs]), mm([r["orc"] for r in runs]), wall])

for line in open(sys.argv[2]):
    name, passes, counts, found, wall = line.rstrip("\n").split("\t")
    n, k, tp, fp, fn = map(int, counts.split())
    rec = tp / (tp + fn) if tp + fn else float("nan")
    pre = tp / (tp + fp) if tp + fp else float("nan")
    f1 = 2 * tp / (2 * tp + fp + fn) if 2 * tp + fp + fn else float("nan")
    label = f"CRD {name} ({passes} pass{'es' if int(passes) != 1 else ''})"
    rows.append([label, "-", str(n), found, f"{rec:.3f}", f"{pre:.3f}", f"{f1:.3f}", "-", "-",
        f"{float(wall):.2f}"])

head = ["scene", "seeds", "photons", "targets found/true", "recall", "precision",
        "F1 (least)", "trajectory error (mm)", "oracle fit (mm)", "wall (s)"]
print("| " + " | ".join(head) + " |")
print("|" + "|".join("---" for _ in head) + "|")
for r in rows:
    print("| " + " | ".join(r) + " |")
EOF

cpu="$(awk -F': ' '/^model name/ { print $2; exit }' /proc/cpuinfo 2>/dev/null || true)"
echo "results.sh: $("$bin" --version), $(nproc 2>/dev/null || echo '?') CPU(s)${cpu:+ ($cpu)}, --backend cpu" >&2
