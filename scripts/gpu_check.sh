#!/usr/bin/env bash
# Issue-6 style check on a GPU host, from the checkout (no install needed; Warp, PyOpenCL and
# moderngl importable): the device's name and driver, `dlac backends`, the backend-agreement
# tests on every backend found (warp:cuda:N, opencl:nvidia:N, ...), `dlac bench --json`, and a
# render of Fig. 11 compared with the golden image.  Results go to ${OUT:-out/gpu}.
# BENCH_ARGS (default --both-floats) passes options to `dlac bench`.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out/gpu}
mkdir -p "$out"
export PYTHONPATH=".${PYTHONPATH:+:$PYTHONPATH}"
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; python3 -c 'import warp; print("warp", warp.__version__)'; } > "$out/device.txt" 2>&1
python3 -m explorer backends | tee "$out/backends.txt"
python3 -m pytest -q -p no:cacheprovider tests/test_kernels.py tests/test_families.py tests/test_sweep.py \
  tests/test_root_bound.py tests/test_cli_backends.py > "$out/tests.txt" 2>&1; tail -3 "$out/tests.txt"
python3 -m explorer bench --json ${BENCH_ARGS:---both-floats} > "$out/bench.json" 2> "$out/bench.log"; tail -2 "$out/bench.log"
python3 -m explorer render scenes/figure11.toml -o "$out/figure11.png" --size 800x500
python3 - "$out/figure11.png" <<'PY'
import sys
sys.path.insert(0, "tests")
from render_support import GOLDEN, differing_share, load_png
share = differing_share(load_png(sys.argv[1]), load_png(GOLDEN / "figure11.png"))
print(f"figure11: share of pixels differing by more than the threshold from the golden image: {share:.5f}")
PY
