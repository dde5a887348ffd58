#!/usr/bin/env bash
# One phase of a GPU-host session that fits the device tool's calls (results under $OUT):
#   PHASE=opencl  (first call: no Warp yet) installs .device/whl, unpacks .device/gl, then the
#                 agreement tests and the bench on opencl:nvidia:0 beside numpy, and the Fig. 11
#                 render through EGL on the card, compared with the golden image
#   PHASE=warp    (after `source .device/bin/setup.sh`) the same on warp:cuda:0, and the end-to-end
#                 and memory rows of every device backend
#   TEST_LIMIT, BENCH_LIMIT   seconds for the tests and the bench (defaults 120, 170)
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out/gpu}; mkdir -p "$out"
phase=${PHASE:-opencl}
step() { echo "=== $(date +%T) $*"; }
if [ "$phase" = opencl ]; then
  mkdir -p /tmp/site
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site .device/whl/*.whl
  for f in .device/gl/*.deb; do [ -e "$f" ] && dpkg -x "$f" /; done; ldconfig
  export PYTHONPATH="/tmp/site${PYTHONPATH:+:$PYTHONPATH}" DLAC_FONT_DIR="$PWD/.device/fonts"
  export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
  be=opencl:nvidia:0; backends=numpy,$be
  workloads=throughput,s_solve,s_family,c_solve,end_to_end
else
  be=warp:cuda:0; backends=numpy,$be,opencl:nvidia:0
  workloads=throughput,s_solve,s_family,c_solve,end_to_end,memory
fi
export PYTHONPATH=".:$PYTHONPATH" PYTHONUNBUFFERED=1
step device
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
nproc; grep -m1 "model name" /proc/cpuinfo
timeout 60 python3 -m explorer backends
step "tests on $be"
DLAC_TEST_BACKENDS=numpy,$be timeout "${TEST_LIMIT:-120}" python3 -m pytest -q -p no:cacheprovider \
  tests/test_kernels.py tests/test_c_solve.py tests/test_gpu_paths.py tests/test_families.py > "$out/tests_$phase.txt" 2>&1
echo "pytest rc=$?"; tail -2 "$out/tests_$phase.txt"; grep -E "^(FAILED|ERROR)" "$out/tests_$phase.txt" | head -20
step "bench $backends"
timeout "${BENCH_LIMIT:-170}" python3 -m explorer bench --json --gpu --budget 3 --backends "$backends" \
  --workloads "$workloads" > "$out/bench_$phase.json" 2> "$out/bench_$phase.log"
echo "bench rc=$?"; grep -vE "^  " "$out/bench_$phase.log" | tail -40
if [ "$phase" = opencl ]; then
  step render
  timeout 60 python3 -m explorer render scenes/figure11.toml -o "$out/figure11.png" --size 800x500 && python3 - "$out/figure11.png" <<'PY'
import sys
sys.path.insert(0, "tests")
from render_support import GOLDEN, differing_share, load_png
share = differing_share(load_png(sys.argv[1]), load_png(GOLDEN / "figure11.png"))
print(f"figure11 on the card: share of pixels off the golden image by more than the threshold: {share:.5f}")
PY
fi
step done
