#!/usr/bin/env bash
# benches/tables.sh [BIN]: every table of docs/performance.md, measured now and printed as
# markdown on standard output, each under its heading (progress on standard error).
#
# BIN (the argument, or the BIN variable) defaults to target/release/vbspc, built with
# `cargo build --release` only if absent. All on the CPU backend; inputs are simulated with
# `vbspc simulate` into a scratch folder removed on exit. About a minute on two cores:
#   - RUNS (default 3) extracts of each of six scenes with `--timings`, round-robin (a round
#     runs every scene once, so the host's drift over minutes falls on all alike), medians;
#   - `vbspc bench --backend cpu --runs BENCH_RUNS` (default 1): methods and scaling sweep;
#   - benches/stream.sh three times (0.025 and 0.1 GB), benches/crd_night.sh on minute-long
#     passes of the night preset (1 and 4 passes);
#   - CRD_NIGHT=N adds benches/crd_night.sh N (about two minutes a pass); default 0, left out.
# The criterion benches (cargo) and benches/gpu.sh (a real GPU) are not run here.
# Needs bash, /usr/bin/time (GNU time), awk and python3 (standard library only).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

root="$(cd "$(dirname "$0")/.." && pwd)"
bin=${1:-${BIN:-}}
if [ -z "$bin" ]; then
  bin="$root/target/release/vbspc"
  [ -x "$bin" ] || (cd "$root" && cargo build --release --quiet)
fi
case $bin in */*) ;; *) bin=$(command -v "$bin" || echo "$bin") ;; esac
[ -x "$bin" ] || { echo "tables.sh: $bin is not an executable" >&2; exit 1; }
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
[ -x /usr/bin/time ] || { echo "tables.sh: needs /usr/bin/time (GNU time) for peak RSS" >&2; exit 1; }
runs=${RUNS:-3}
bench_runs=${BENCH_RUNS:-1}
crd=${CRD_NIGHT:-0}
cd "$root"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
t0=$(date +%s.%N)
log() { echo "tables.sh: $*" >&2; }

# The scenes of the stage table: NAME and how it is simulated.
scenes=(table1 headline issue night60 noise m30db)
log "simulating the scenes"
for s in "${scenes[@]}"; do
  case $s in
    issue) args=(--scenario "$here/issue-scene.toml") ;;
    night60) args=(--preset night --duration 60) ;;
    *) args=(--preset "$s") ;;
  esac
  "$bin" simulate "${args[@]}" -o "$tmp/$s.csv" >/dev/null 2>"$tmp/sim.err" ||
    { cat "$tmp/sim.err" >&2; exit 1; }
done

log "extracting each scene $runs times with --timings"
for r in $(seq "$runs"); do
  for s in "${scenes[@]}"; do
    start=$(date +%s.%N)
    /usr/bin/time -f "%M" -o "$tmp/$s.$r.rss" "$bin" extract "$tmp/$s.csv" -o "$tmp/$s.labels.csv" \
      --backend cpu --timings 2>"$tmp/$s.$r.err" >/dev/null || { cat "$tmp/$s.$r.err" >&2; exit 1; }
    end=$(date +%s.%N)
    echo "$start $end" >"$tmp/$s.$r.wall"
  done
done
for s in "${scenes[@]}"; do
  "$bin" score "$tmp/$s.csv" "$tmp/$s.labels.csv" >"$tmp/$s.score" 2>/dev/null || true
done

log "vbspc bench --backend cpu --runs $bench_runs"
/usr/bin/time -f "%e %M" -o "$tmp/bench.time" "$bin" bench --backend cpu --runs "$bench_runs" \
  --out "$tmp/bench" >/dev/null 2>"$tmp/bench.err" || { cat "$tmp/bench.err" >&2; exit 1; }

log "benches/stream.sh"
BIN=$bin HEADER=1 benches/stream.sh 0.025 --block-photons 262144 >"$tmp/stream.md"
BIN=$bin HEADER=0 benches/stream.sh 0.1 --block-photons 262144 >>"$tmp/stream.md"
BIN=$bin HEADER=0 benches/stream.sh 0.1 >>"$tmp/stream.md"

log "benches/crd_night.sh on minute-long passes"
BIN=$bin HEADER=1 SIM_ARGS="--preset night --duration 60" benches/crd_night.sh 1 >"$tmp/batch.md"
BIN=$bin HEADER=0 SIM_ARGS="--preset night --duration 60" benches/crd_night.sh 4 >>"$tmp/batch.md"
if [ "$crd" -gt 0 ]; then
  log "benches/crd_night.sh $crd"
  BIN=$bin benches/crd_night.sh "$crd" >"$tmp/crd.md"
fi
t1=$(date +%s.%N)

python3 - "$tmp" "$runs" "$bench_runs" "$crd" "$t0" "$t1" "$("$bin" --version)" "${scenes[@]}" <<'PY'
import csv, os, re, statistics as st, sys
d, runs, bench_runs, crd, t0, t1, version = sys.argv[1:8]
scenes = sys.argv[8:]
runs = int(runs)
label = {
    "table1": "Table 1 (`--preset table1`)",
    "headline": "headline (`--preset headline`)",
    "issue": "`issue scene`: 60 s, 1 kHz, -20 dB, P_s 1 %",
    "night60": "60 s, 1 kHz, -20 dB, P_s 2 % (`--preset night --duration 60`)",
    "noise": "noise only (`--preset noise`)",
    "m30db": "-30 dB (`--preset m30db`)",
}
stages = ["prepare", "vote", "cluster+fit", "track-before-detect", "contest+settle", "polish+labels"]
def sp(n):
    return f"{n:,}".replace(",", " ")
def e(x):
    m, x = f"{x:.2e}".split("e")
    return f"{m}e{int(x)}"
def ms(x):
    return f"{x:.0f}" if x >= 10 else f"{x:.1f}"

info = {}
for s in scenes:
    per = []
    for r in range(1, runs + 1):
        text = open(f"{d}/{s}.{r}.err").read()
        a, b = map(float, open(f"{d}/{s}.{r}.wall").read().split())
        st_ms = {m.group(1): float(m.group(2)) for m in re.finditer(r"^\s+(\S+)\s+([0-9.]+) ms", text, re.M)}
        wins = re.search(r"^\s+vote\s+[0-9.]+ ms\s+\((\d+)x\)", text, re.M)
        pairs = re.search(r"pairs voted\s+(\S+)", text)
        photons = re.search(r"(\d+) photons,", text)
        rss = int(open(f"{d}/{s}.{r}.rss").read().split()[-1])
        per.append(dict(wall=b - a, st=st_ms, windows=int(wins.group(1)) if wins else 0,
                        pairs=float(pairs.group(1)) if pairs else 0.0, photons=int(photons.group(1)), rss=rss))
    score = open(f"{d}/{s}.score").read()
    f1 = re.search(r"F1 (\S+)", score)
    info[s] = dict(per=per, f1=f1.group(1) if f1 else "-")

cpu = "?"
for line in open("/proc/cpuinfo"):
    if line.startswith("model name"):
        cpu = line.split(":", 1)[1].strip()
        break
load = open("/proc/loadavg").read().split()[:3]
print(f"Measured by `benches/tables.sh` with {version}: {os.cpu_count()} cores of an \"{cpu}\", "
      f"load average {' '.join(load)} at the end; {float(t1) - float(t0):.0f} s in all.")
print()

print("## Where the time goes")
print()
print(f"`benches/tables.sh`: `vbspc extract IN -o OUT --backend cpu --timings`, median ms of {runs} runs "
      "per stage, and the whole process by the "
      "wall clock; the scenes alternate run by run.")
print()
print("| scene | photons | " + " | ".join(stages) + " | whole process |")
print("|---|---:|" + "---:|" * len(stages) + "---:|")
for s in scenes:
    per = info[s]["per"]
    cells = []
    for k in stages:
        vals = [p["st"][k] for p in per if k in p["st"]]
        cells.append(ms(st.median(vals)) if vals else "-")
    wall = st.median(p["wall"] for p in per) * 1e3
    print(f"| {label[s]} | {sp(per[0]['photons'])} | " + " | ".join(cells) + f" | {ms(wall)} |")
print()

print("## Whole process")
print()
print(f"`benches/tables.sh`: the same runs. Wall clock of the whole process (simulated CSV in, "
      f"labels CSV out) over {runs} runs; the windows and pairs the vote stage voted; F1 of the "
      "labels against the simulated truth (`vbspc score`).")
print()
print("| scene | photons | windows | pairs voted | vote stage Mpairs/s | whole process, median (range) | F1 |")
print("|---|---:|---:|---:|---:|---:|---:|")
for s in scenes:
    per = info[s]["per"]
    w = [p["wall"] for p in per]
    vote = st.median(p["st"].get("vote", 0) for p in per)
    mp = f"{per[0]['pairs'] / vote / 1e3:.0f}" if vote else "-"
    print(f"| {label[s]} | {sp(per[0]['photons'])} | {per[0]['windows']} | {e(per[0]['pairs'])} | {mp} "
          f"| {st.median(w):.2f} s ({min(w):.2f} to {max(w):.2f}) | {info[s]['f1']} |")
print()

print("## How the cost grows (`vbspc bench`)")
print()
sc = list(csv.DictReader(open(f"{d}/bench/bench_scaling.csv")))
size = [r for r in sc if r["window_s"] == "0.05" and r["noise_per_pulse"] == "1"]
rest = [r for r in sc if r not in size]
per_point = "one run a point" if bench_runs == "1" else f"median of {bench_runs} runs a point, one above 10^6 photons"
print(f"`vbspc bench --backend cpu --runs {bench_runs}` (`benches/tables.sh`): VBSPC on the CPU with a fixed "
      f"window on 1 kHz scenes, {per_point}. The size series, 1 noise photon a pulse, T = 0.05 s:")
print()
print("| duration (s) | photons | pairs | ms | photons/s | µs/photon |")
print("|---:|---:|---:|---:|---:|---:|")
for r in size:
    n, t = int(r["photons"]), float(r["ms"])
    print(f"| {sp(int(float(r['duration_s'])))} | {sp(n)} | {e(float(r['pairs']))} | {t:.0f} "
          f"| {sp(round(n / t * 1e3))} | {t * 1e3 / n:.2f} |")
print()
print("Window and noise rate (Mpairs/s: the pairs over the whole extract's time):")
print()
print("| duration (s) | window T (s) | noise per pulse | photons | pairs | pairs/photon | ms | Mpairs/s |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|")
for r in rest:
    n, p, t = int(r["photons"]), float(r["pairs"]), float(r["ms"])
    print(f"| {r['duration_s']} | {r['window_s']} | {r['noise_per_pulse']} | {sp(n)} | {e(p)} "
          f"| {p / n:.0f} | {t:.0f} | {p / t / 1e3:.0f} |")
print()

print("### Methods on identical inputs")
print()
print(f"`vbspc bench --backend cpu --runs {bench_runs}` (`benches/tables.sh`, the same run): VBSPC's time, then each "
      "method's as a ratio to it, measured in the same run; F1 against the simulated truth.")
print()
rows = list(csv.DictReader(open(f"{d}/bench/bench_methods.csv")))
methods = []
for r in rows:
    if r["method"] not in methods:
        methods.append(r["method"])
print("| scene | photons | " + " | ".join(methods) + " |")
print("|---|---:|" + "---:|" * len(methods))
by = {}
for r in rows:
    by.setdefault((r["scene"], r["photons"]), {})[r["method"]] = r
for (scene, photons), m in by.items():
    cells = []
    for k in methods:
        r = m.get(k)
        if r is None:
            cells.append("-")
        elif float(r["ratio_to_vbspc_cpu"]) == 1.0 and k.startswith("VBSPC"):
            cells.append(f"{float(r['ms']):.0f} ms (F1 {float(r['f1']):.3f})")
        else:
            cells.append(f"{float(r['ratio_to_vbspc_cpu']):.2f}x (F1 {float(r['f1']):.3f})")
    print(f"| {scene} | {sp(int(photons))} | " + " | ".join(cells) + " |")
print()

print("## The vote stage alone (criterion)")
print()
print("Not run here (cargo): `benches/criterion.sh vote`.")
print()
print("## Memory")
print()
print("Peak resident memory (GNU `/usr/bin/time`, `%M`), CPU backend. `extract` rows: the runs "
      "above (median); `vbspc bench`: the whole run above, whose largest input (10^7 photons) is "
      "held in memory.")
print()
print("| command | photons | peak RSS | per photon |")
print("|---|---:|---:|---:|")
for s in scenes:
    per = info[s]["per"]
    rss = st.median(p["rss"] for p in per) * 1024
    n = per[0]["photons"]
    print(f"| `extract`, {label[s]} | {sp(n)} | {rss / 2**20:.1f} MiB | {sp(round(rss / n))} B |")
bt, brss = open(f"{d}/bench.time").read().split()[-2:]
big = max(int(r["photons"]) for r in sc)
print(f"| `vbspc bench --backend cpu --runs {bench_runs}` ({float(bt):.0f} s) | {sp(big)} | "
      f"{int(brss) / 2**20:.2f} GiB | {int(brss) * 1024 / big:.0f} B |")
print()
print("### Streaming a table through `extract - -o -`")
print()
print("`benches/stream.sh 0.025 --block-photons 262144`, `benches/stream.sh 0.1 --block-photons 262144`, "
      "`benches/stream.sh 0.1` (the night preset simulated onto the pipe, never stored):")
print()
print(open(f"{d}/stream.md").read().rstrip())
print()
print("### `vbspc batch`, one pass at a time")
print()
print("`SIM_ARGS=\"--preset night --duration 60\" benches/crd_night.sh 1`, then `... 4` (minute-long "
      "passes of the night preset written as one CRD file):")
print()
print(open(f"{d}/batch.md").read().rstrip())
print()
print("## A CRD night (`benches/crd_night.sh`)")
print()
if int(crd) > 0:
    print(f"`benches/crd_night.sh {crd}` (10-minute LEO passes at 2 kHz, `benches/crd-night.toml`):")
    print()
    print(open(f"{d}/crd.md").read().rstrip())
else:
    print("Not run here (about two minutes a pass): `CRD_NIGHT=1 benches/tables.sh` or `benches/crd_night.sh 1`.")
print()
print("## The GPU")
print()
print("Not run here: `benches/gpu.sh` on a machine with a GPU.")
PY
end=$(date +%s.%N)
log "done in $(awk -v a="$t0" -v b="$end" 'BEGIN {printf "%.0f", b - a}') s"
