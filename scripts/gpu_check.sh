#!/usr/bin/env bash
# Issue-6 style check on a GPU host, from the checkout (no install needed; PyPI wheels of
# PyOpenCL, moderngl and, when present, Warp on PYTHONPATH): the device's name and driver,
# `dlac backends`, the backend-agreement tests, `dlac bench --json`, and a render of Fig. 11
# compared with the golden image.  Results go to ${OUT:-out/gpu}, file names tagged ${TAG:-all}.
#   DLAC_TEST_BACKENDS=numpy,warp:cuda:0   narrows the tests (tests/conftest.py)
#   BENCH_ARGS="--gpu --both-floats --backends numpy,warp:cuda:0"   options of `dlac bench`
#   (scripts/gpu_session.sh runs the same in phases that fit the device tool's calls)
#   NO_RENDER=1   skips the render
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out/gpu}
tag=${TAG:-all}
mkdir -p "$out"
export PYTHONPATH=".${PYTHONPATH:+:$PYTHONPATH}"
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
  python3 -c 'import warp; print("warp", warp.__version__)' 2>/dev/null || echo "warp not installed"
  python3 -c 'import pyopencl as cl; [print("opencl:", p.name, p.version, [d.name for d in p.get_devices()]) for p in cl.get_platforms()]'
} > "$out/device_$tag.txt" 2>&1
cat "$out/device_$tag.txt"
python3 -m explorer backends | tee "$out/backends_$tag.txt"
python3 -m pytest -q -p no:cacheprovider tests/test_kernels.py tests/test_c_solve.py tests/test_families.py \
  tests/test_sweep.py tests/test_gpu_paths.py > "$out/tests_$tag.txt" 2>&1; tail -3 "$out/tests_$tag.txt"
python3 -m explorer bench --json ${BENCH_ARGS:---gpu --both-floats} > "$out/bench_$tag.json" 2> "$out/bench_$tag.log"
tail -4 "$out/bench_$tag.log"
[ -n "${NO_RENDER:-}" ] && exit 0
python3 -m explorer render scenes/figure11.toml -o "$out/figure11.png" --size 800x500
python3 - "$out/figure11.png" <<'PY'
import sys
sys.path.insert(0, "tests")
from render_support import GOLDEN, differing_share, load_png
share = differing_share(load_png(sys.argv[1]), load_png(GOLDEN / "figure11.png"))
print(f"figure11: share of pixels differing by more than the threshold from the golden image: {share:.5f}")
PY
