#!/usr/bin/env bash
# benches/sparse_limit.sh [BIN]: the sparsest low-rate pass vbspc reports, as a table over
# signal returns a second and tracking-gate width, for docs/algorithm.md section 16.
#
# Each cell: SEEDS (default 20) passes of a 10 Hz station on a circular orbit 1100 km up (300 s,
# highest elevation 45 degrees at 20 s before the middle), its tracking gate centred on a
# prediction 8 ms and 20 m off, 2 cm jitter, noise photons uniform over the gate at each rate of
# NOISE (default "0.3 1 3" a second), a table each; the orbit's range is written as the simulator's range polynomial
# (degree 20 about the middle, within 0.01 mm of the orbit). A pass counts as found where
# `vbspc score` gives F1 >= 0.95. Prints markdown tables: passes found of SEEDS per cell.
# About a minute on two cores. Needs python3 (standard library only).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin=${1:-${BIN:-$root/target/release/vbspc}}
[ -x "$bin" ] || (cd "$root" && cargo build --release --quiet)
seeds=${SEEDS:-20}
noise=${NOISE:-0.3 1 3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$bin" "$tmp" "$seeds" "$noise" <<'PY'
import math, subprocess, sys
bin, tmp, seeds = sys.argv[1], sys.argv[2], int(sys.argv[3])
noises = [float(x) for x in sys.argv[4].split()]
GM, RE = 3.986004418e14, 6.378137e6
RATE, DURATION, ALT, ELEV, T_CA = 10.0, 300.0, 1100e3, 45.0, -20.0

def orbit(x):
    """Range (m) from a station on a sphere to the circular orbit, x s from the middle."""
    a = RE + ALT
    w = math.sqrt(GM / a ** 3)
    e = math.radians(ELEV)
    beta = math.acos(RE * math.cos(e) / a) - e
    th = w * (x - T_CA)
    p = (a * math.sin(th), a * math.cos(th) * math.sin(beta), a * math.cos(th) * math.cos(beta) - RE)
    return math.sqrt(sum(v * v for v in p))

def monomials(deg=20):
    """The orbit's range as sum c_i x^i on [-D/2, D/2]: Chebyshev interpolation, then powers."""
    h, n = DURATION / 2, deg + 1
    nodes = [math.cos(math.pi * (k + 0.5) / n) for k in range(n)]
    f = [orbit(h * z) for z in nodes]
    cheb = [(2 - (j == 0)) / n * sum(f[k] * math.cos(math.pi * j * (k + 0.5) / n) for k in range(n))
            for j in range(n)]
    # T_j as power series in z, then z = x / h.
    t_prev, t_cur = [1.0], [0.0, 1.0]
    power = [cheb[0]] + [0.0] * deg
    for j in range(1, n):
        for i, c in enumerate(t_cur):
            power[i] += cheb[j] * c
        t_next = [2 * c for c in [0.0] + t_cur]
        for i, c in enumerate(t_prev):
            t_next[i] -= c
        t_prev, t_cur = t_cur, t_next
    coeffs = [c / h ** i for i, c in enumerate(power)]
    worst = max(abs(sum(c * x ** i for i, c in enumerate(coeffs)) - orbit(x))
                for x in [DURATION * (k / 600 - 0.5) for k in range(601)])
    assert worst < 1e-5, worst
    return coeffs

coeffs = monomials()
returns = [0.1, 0.2, 0.3, 0.5, 1.0]
gates = [500.0, 1000.0, 2000.0, 3000.0]
def found(rs, gate, noise):
    n = 0
    for seed in range(1, seeds + 1):
        scene = f"{tmp}/s.toml"
        with open(scene, "w") as fh:
            fh.write(f"seed = {seed}\nrep_rate = {RATE}\nduration = {DURATION}\n"
                     f"t_start = 30000.0\nps = {rs / RATE}\nlam = {noise / RATE}\n"
                     f"gate = {gate}\ngate_mode = \"tracking\"\ntime_bias = 0.008\n"
                     f"range_bias = -20.0\njitter = 0.02\n"
                     f"targets = [[{', '.join(repr(c) for c in coeffs)}]]\n")
        run = lambda *a: subprocess.run([bin, *a], check=True, capture_output=True, text=True).stdout
        run("simulate", "--scenario", scene, "-o", f"{tmp}/p.csv", "-q")
        run("extract", f"{tmp}/p.csv", "-o", f"{tmp}/l.csv", "--backend", "cpu", "-q")
        words = run("score", f"{tmp}/p.csv", f"{tmp}/l.csv", "-q").split()
        n += float(words[words.index("F1") + 1]) >= 0.95
    return n

for noise in noises:
    print(f"Passes found (F1 >= 0.95) of {seeds}, {noise:g} noise photons a second:")
    print()
    print("| returns a second | " + " | ".join(f"{g:.0f} m gate" for g in gates) + " |")
    print("|---:|" + "---:|" * len(gates))
    for rs in returns:
        print(f"| {rs:g} | " + " | ".join(str(found(rs, g, noise)) for g in gates) + " |")
    print()
PY
