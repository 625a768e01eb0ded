#!/usr/bin/env bash
# benches/guard.sh [--record] [BIN]: a minute's guard against a slowdown, as ratios measured in
# one run (so the host's speed cancels), against the ratios recorded in benches/guard.tsv.
#
# Each figure is the median wall time of 3 runs (CPU backend), over a yardstick measured in the
# same run: simulating an hour of the night preset (a plain loop of random draws, none of the
# extraction's code). The figures:
#   - dense pass 10 s, 40 s: `extract` of a 2 kHz, 0 dB CRD pass (benches/crd-night.toml),
#     per record; their ratio shows a stage that grows faster than the records;
#   - dense pass 600 s: the whole pass of benches/crd_night.sh, per record, where its gate over
#     the pass is wide enough for the searches of sparse passes to apply;
#   - Table 1, headline: `extract` of the presets, whole process.
# A figure more than 3 times its recorded ratio is a regression (exit status 1); --record
# writes the ratios measured now as the new record. Needs python3 (standard library only).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
record=0
if [ "${1:-}" = --record ]; then record=1; shift; fi
bin=${1:-${BIN:-$root/target/release/vbspc}}
[ -x "$bin" ] || (cd "$root" && cargo build --release --quiet)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
"$bin" simulate --scenario "$root/benches/crd-night.toml" --duration 10 -o d10.frd -q
"$bin" simulate --scenario "$root/benches/crd-night.toml" --duration 40 -o d40.frd -q
"$bin" simulate --scenario "$root/benches/crd-night.toml" -o d600.frd -q
"$bin" simulate --preset table1 -o t1.csv -q
"$bin" simulate --preset headline -o hl.csv -q
python3 - "$bin" "$root/benches/guard.tsv" "$record" <<'PY'
import subprocess, sys, time
bin, recorded, record = sys.argv[1], sys.argv[2], sys.argv[3] == "1"

def median_s(args):
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([bin] + args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return sorted(times)[1]

def records(path):
    return sum(1 for line in open(path) if line.startswith("10 "))

yard = median_s(["simulate", "--preset", "night", "--duration", "3600", "-o", "yard.csv", "-q"])
extract = lambda f: median_s(["extract", f, "-o", "l.csv", "--backend", "cpu", "-q"])
d10, d40 = extract("d10.frd") / records("d10.frd"), extract("d40.frd") / records("d40.frd")
d600 = extract("d600.frd") / records("d600.frd")
now = {
    "dense pass 10 s, per record": d10 / yard,
    "dense pass 40 s, per record": d40 / yard,
    "dense pass 600 s, per record": d600 / yard,
    "dense 40 s over 10 s, per record": d40 / d10,
    "Table 1, whole process": extract("t1.csv") / yard,
    "headline, whole process": extract("hl.csv") / yard,
}
if record:
    with open(recorded, "w") as fh:
        fh.write("# benches/guard.sh --record: each figure over the yardstick (the last over the 10 s pass)\n")
        for k, v in now.items():
            fh.write(f"{k}\t{v:.6g}\n")
    print(f"recorded in {recorded} (yardstick {yard:.2f} s)")
    sys.exit(0)
was = {}
for line in open(recorded):
    if line.startswith("#") or not line.strip():
        continue
    k, v = line.rstrip("\n").split("\t")
    was[k] = float(v)
print(f"yardstick (simulate an hour of the night preset): {yard:.2f} s")
print("| figure | ratio now | recorded | now / recorded |")
print("|---|---:|---:|---:|")
worst = 0.0
for k, v in now.items():
    r = v / was[k] if k in was else float("nan")
    worst = max(worst, r) if r == r else worst
    print(f"| {k} | {v:.4g} | {was.get(k, float('nan')):.4g} | {r:.2f} |")
if worst > 3.0:
    print(f"guard: a figure is {worst:.1f} times its recorded ratio: a regression", file=sys.stderr)
    sys.exit(1)
PY
