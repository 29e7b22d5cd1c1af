#!/usr/bin/env bash
# The study's speed on one thread against a vectorised numpy implementation of the same work
# (scripts/numpy_study.py), and a statistical check that both give the same RMSE curves.
#
# Usage: [ROUNDS=5] scripts/compare_speed.sh [RUNS]   (default 1000; from anywhere in the repository)
# Needs: cargo; python3 >= 3.11 with numpy (pip install numpy, or apt-get install python3-numpy).
# Prints both times (best of ROUNDS each, default 5; the two run alternately, so that a busy minute
# of a shared machine slows both), their ratio, and the check (exit 1 if it fails).
set -euo pipefail
runs="${1:-1000}"
rounds="${ROUNDS:-5}"
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
python3 -c "import numpy" 2>/dev/null || {
    echo "numpy is missing: pip install numpy (or apt-get install python3-numpy)" >&2
    exit 2
}
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
sed -E "s/^runs = [0-9]+/runs = $runs/" scenarios/paper-2013.toml >"$tmp/scenario.toml"
cargo build --release -q -p registration-sim --example paper
bin="${CARGO_TARGET_DIR:-target}/release/examples/paper"
best() { sort -n | head -1; }
# One thread for both: rayon's pool, and any BLAS threads numpy might start.
export RAYON_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
for _ in $(seq "$rounds"); do
    "$bin" "$tmp/scenario.toml" 2>&1 >"$tmp/ours.txt" | sed -n 's/^study: \([0-9.]*\) ms/\1/p' >>"$tmp/ours.ms"
    python3 scripts/numpy_study.py "$tmp/scenario.toml" --se "$tmp/se.json" 2>&1 >"$tmp/numpy.txt" |
        sed -n 's/^study: \([0-9.]*\) ms/\1/p' >>"$tmp/numpy.ms"
done
ours=$(best <"$tmp/ours.ms")
theirs=$(best <"$tmp/numpy.ms")
echo "paper-2013, $runs runs x 200 scans, one thread (best of $rounds, run alternately):"
echo "  registration-sim: $ours ms"
echo "  numpy:            $theirs ms"
python3 - "$ours" "$theirs" <<PY
import sys
ours, theirs = float(sys.argv[1]), float(sys.argv[2])
print(f"  ratio numpy / ours: {theirs / ours:.1f}x")
PY
# The same curves? Per metric, at scan 50 and the last scan: the difference of the mean squared
# errors over runs within 4 standard errors (of the difference, taking numpy's spread for both).
python3 - "$tmp/ours.txt" "$tmp/se.json" <<'PY'
import json, math, re, sys
se = json.load(open(sys.argv[2]))
bad, n = [], 0
for line in open(sys.argv[1]):
    m = re.match(r"(\S+)\s+(\S+) \(scan (\d+): (\S+)\)", line)
    if not m:
        continue
    name, last, mid, at_mid = m.group(1), float(m.group(2)), m.group(3), float(m.group(4))
    scans = sorted(se[name], key=int)
    for k, v in ((scans[-1], last), (mid, at_mid)):
        if name.endswith("_deg"):
            v = math.radians(v)
        ours = v if name.endswith("_nees") else v * v
        mean, s = se[name][k]
        z = (ours - mean) / (math.sqrt(2.0) * s) if s > 0 else 0.0
        n += 1
        if abs(z) > 4.0:
            bad.append(f"{name} at scan {k}: ours {ours:.6g}, numpy {mean:.6g} ({z:+.1f} standard errors)")
print(f"  curves: {n - len(bad)} of {n} values (every metric at scan 50 and the last) within 4 standard errors")
for b in bad:
    print("   ", b)
sys.exit(1 if bad else 0)
PY
