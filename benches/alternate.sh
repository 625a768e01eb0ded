#!/usr/bin/env bash
# Two builds of vbspc on the same input, alternated run by run (A, B, A, B, ...), so that the
# host's drift over minutes falls on both alike: prints each build's wall-clock seconds and vote
# stage (`extract --timings`) and the median per-round ratio B / A of each. Without INPUT the
# issue's scene is simulated by A: the `night` preset's fields for 60 s at P_s 1 % (60 396
# photons). Extra flags go to both extracts (default `--backend cpu`).
# Usage: benches/alternate.sh A_BIN B_BIN [ROUNDS] [INPUT] [extract flags...]
# e.g.   git worktree add /tmp/old REV && (cd /tmp/old && cargo build --release)
#        cargo build --release
#        benches/alternate.sh /tmp/old/target/release/vbspc target/release/vbspc 25
set -euo pipefail
a=$1 b=$2 rounds=${3:-15} input=${4:-}
shift $(($# < 4 ? $# : 4))
flags=("$@")
[ ${#flags[@]} -gt 0 ] || flags=(--backend cpu)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ -z "$input" ]; then
  cat >"$tmp/issue.toml" <<'TOML'
seed = 11
rep_rate = 1000.0
duration = 60.0
t_start = 0.0
ps = 0.01
snr_db = -20.0
gate = 30.0
gate_mode = "tracking"
time_bias = 0.002
jitter = 0.01
targets = [[36000000.0, 3.0, 0.0002]]
TOML
  "$a" simulate --scenario "$tmp/issue.toml" -o "$tmp/issue.csv" >/dev/null 2>&1
  input=$tmp/issue.csv
fi
for r in $(seq "$rounds"); do
  for bin in "$a" "$b"; do
    start=$(date +%s.%N)
    vote=$("$bin" extract "$input" -o "$tmp/labels.csv" --timings "${flags[@]}" 2>&1 |
      awk '$1 == "vote" { print $2 }')
    printf '%s %s ' "$(python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$start" "$(date +%s.%N)")" "$vote"
  done
  echo
done >"$tmp/rounds"
python3 - "$tmp/rounds" <<'PY'
import statistics as st, sys
rows = [list(map(float, l.split())) for l in open(sys.argv[1])]
for k, name in [(0, "A"), (2, "B")]:
    w = [r[k] for r in rows]
    print(f"{name}: whole process {min(w):.3f}-{max(w):.3f} s (median {st.median(w):.3f}), "
          f"vote stage median {st.median(r[k + 1] for r in rows):.0f} ms")
ratio = lambda k: [r[k + 2] / r[k] for r in rows]
print(f"median per-round ratio B/A over {len(rows)} rounds: whole process "
      f"{st.median(ratio(0)):.3f} ({min(ratio(0)):.3f} to {max(ratio(0)):.3f}), "
      f"vote stage {st.median(ratio(1)):.3f}")
PY
