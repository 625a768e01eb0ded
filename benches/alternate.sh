#!/usr/bin/env bash
# Two builds of vbspc on the same input, alternated run by run (A, B, A, B, ...), so that the
# host's drift over minutes falls on both alike: prints each build's wall-clock seconds and the
# median of every `extract --timings` stage, and the median per-round ratio B / A of each. Without INPUT the
# issue's scene is simulated by A: the `night` preset's fields for 60 s at P_s 1 % (60 396
# photons). Extra flags go to both extracts (default `--backend cpu`).
# Usage: benches/alternate.sh A_BIN B_BIN [ROUNDS] [INPUT] [extract flags...]
# e.g.   git worktree add /tmp/old REV && (cd /tmp/old && cargo build --release)
#        cargo build --release
#        benches/alternate.sh /tmp/old/target/release/vbspc target/release/vbspc 25
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
a=$1 b=$2 rounds=${3:-15} input=${4:-}
shift $(($# < 4 ? $# : 4))
flags=("$@")
[ ${#flags[@]} -gt 0 ] || flags=(--backend cpu)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ -z "$input" ]; then
  "$a" simulate --scenario "$here/issue-scene.toml" -o "$tmp/issue.csv" >/dev/null 2>&1
  input=$tmp/issue.csv
fi
for r in $(seq "$rounds"); do
  for bin in "$a" "$b"; do
    start=$(date +%s.%N)
    "$bin" extract "$input" -o "$tmp/labels.csv" --timings "${flags[@]}" >"$tmp/out" 2>&1
    # One line a run: the wall-clock seconds, then each `--timings` stage as name=ms.
    printf '%s' "$(python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$start" "$(date +%s.%N)")"
    awk '$3 == "ms" { printf " %s=%s", $1, $2 }' "$tmp/out"
    echo
  done
done >"$tmp/runs"
python3 - "$tmp/runs" <<'PY'
import statistics as st, sys
runs = [l.split() for l in open(sys.argv[1])]
runs = [(float(r[0]), dict((k, float(v)) for k, v in (f.split("=") for f in r[1:]))) for r in runs]
a, b = runs[0::2], runs[1::2]
stages = [k for k in a[0][1] if all(k in r[1] for r in runs)]
for name, side in [("A", a), ("B", b)]:
    w = [r[0] for r in side]
    print(f"{name}: whole process {min(w):.3f}-{max(w):.3f} s (median {st.median(w):.3f}); stage medians "
          + ", ".join(f"{k} {st.median(r[1][k] for r in side):.0f} ms" for k in stages))
# A stage that took no measurable time in a round of A has no ratio there ("-" where none has).
ratio = lambda f: [f(y) / f(x) for x, y in zip(a, b) if f(x) > 0]
whole = ratio(lambda r: r[0])
med = lambda v: f"{st.median(v):.3f}" if v else "-"
print(f"median per-round ratio B/A over {len(a)} rounds: whole process "
      f"{st.median(whole):.3f} ({min(whole):.3f} to {max(whole):.3f}), "
      + ", ".join(f"{k} {med(ratio(lambda r: r[1][k]))}" for k in stages))
PY
