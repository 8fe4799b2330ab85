#!/usr/bin/env bash
# Batch-evaluation throughput of lobes and Mitsuba 3 side by side, in one run on this machine:
# anisotropic GGX (alpha 0.05 along T, 0.3 along B, F = 1) on 2^22 random pairs, alternating the
# two ROUNDS times, then the medians and their ratio. Also prints lobes' 3-lobe matte_finished_steel rate.
# Needs Mitsuba 3 as ../shared/anchors/README.md installs it ($MITSUBA_PYTHON, default /tmp/mitsuba-venv).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${MITSUBA_PYTHON:-/tmp/mitsuba-venv/bin/python}
ANCHORS=${LOBES_ANCHORS:-../shared/anchors}
ROUNDS=${ROUNDS:-5}
export DRJIT_LIBLLVM_PATH=${DRJIT_LIBLLVM_PATH:-/usr/lib/x86_64-linux-gnu/libLLVM-19.so}
cargo build --release --locked -q -p lobes-cli
lobes_rates=() mitsuba_rates=() steel_rates=()
for r in $(seq "$ROUNDS"); do
  l=$("${CARGO_TARGET_DIR:-target}/release/lobes" bench ggx_anisotropic matte_finished_steel --json)
  lobes_rates+=("$(echo "$l" | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["m_evals_per_s"])')")
  steel_rates+=("$(echo "$l" | python3 -c 'import json,sys; print(json.load(sys.stdin)[1]["m_evals_per_s"])')")
  m=$("$PY" "$ANCHORS/mitsuba_eval.py" --bench)
  mitsuba_rates+=("$(echo "$m" | sed -E 's/.*: ([0-9.]+) M evals.*/\1/')")
  echo "round $r: lobes ggx ${lobes_rates[-1]}  mitsuba ggx ${mitsuba_rates[-1]}  lobes matte_finished_steel ${steel_rates[-1]}  (M evals/s)"
done
python3 - "${lobes_rates[*]}" "${mitsuba_rates[*]}" "${steel_rates[*]}" <<'PY'
import statistics, sys
l, m, s = ([float(x) for x in a.split()] for a in sys.argv[1:4])
ratios = [a / b for a, b in zip(l, m)]
print(f"median M evals/s: lobes ggx {statistics.median(l):.1f}, mitsuba ggx {statistics.median(m):.1f}, "
      f"ratio {statistics.median(l) / statistics.median(m):.2f} (median of per-round ratios {statistics.median(ratios):.2f}); "
      f"lobes matte_finished_steel {statistics.median(s):.1f}")
PY
