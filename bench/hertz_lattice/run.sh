#!/usr/bin/env bash
# Force against depth of a rigid sphere pressed into an FCC block (bench/hertz_lattice/fcc_block.toml), for the
# block as given (0.1 m deep) and twice as deep, against Hertz's half-space P = (4/3) E* sqrt(R) d^(3/2): prints
# depth, contact radius in spacings a/l = sqrt(R d)/l, force, force / Hertz, and the exponent fitted over
# a/l in [1.5, 2.8]. Usage: bash bench/hertz_lattice/run.sh [threads]
set -euo pipefail
cd "$(dirname "$0")/../.."
threads=${1:-2}
numfrac=build/release/numfrac
[[ -x $numfrac ]] || { echo "build first: cmake --preset release && cmake --build --preset release" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# depth (m), top layer z (m): 14 or 28 layers of sqrt(2) x 1 cm / 2
for case in "0.1 0.0989949494" "0.2 0.1979898987"; do
  read -r height top <<<"$case"
  centre=$(python3 -c "print($top + 0.005 + 0.2 + 0.0002)")
  OMP_NUM_THREADS=$threads $numfrac run bench/hertz_lattice/fcc_block.toml --out "$out/h$height" --quiet \
    --set "geometry.shape.max=[0.1202081528, 0.1202081528, $height]" \
    --set "indenters.press.center=[0.0, 0.0, $centre]" >/dev/null
  python3 - "$out/h$height/diagnostics.csv" "$top" "$height" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
top, height = float(sys.argv[2]), float(sys.argv[3])
E, R, l = 1.0e9, 0.2, 0.01
start = top + 0.005 + R
print(f"block {height} m deep: depth_m a_over_l force_N force_over_hertz")
xs, ys = [], []
for r in rows:
    d, f = start - float(r["press.z"]), float(r["press.fz"])
    if d <= 0: continue
    a = math.sqrt(R * d) / l
    ratio = f / (4 / 3 * E * math.sqrt(R) * d ** 1.5)
    if 1.5 <= a <= 2.8:
        xs.append(math.log(d)); ys.append(math.log(f))
    if int(r["step"]) % 200 == 0: print(f"  {d:.5f} {a:.2f} {f:.5g} {ratio:.3f}")
mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
print(f"  exponent over a/l 1.5-2.8: {slope:.3f} (Hertz 1.5)")
PY
done
