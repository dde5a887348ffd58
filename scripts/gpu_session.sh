#!/usr/bin/env bash
# One GPU-host session in phases, from the checkout (PyOpenCL, moderngl and, for PHASE=warp,
# Warp on PYTHONPATH).  Everything goes to $OUT (log + one tarball of the details).
#   PHASE=opencl   device info, backends, agreement tests and bench on opencl:nvidia:0, copy
#                  rates, the driver's PTX, the Fig. 11 render against its golden image
#   PHASE=warp     agreement tests and bench on warp:cuda:0, Nsight Compute profile, resource usage
#   BENCH_ARGS     options of `dlac bench` (default: --gpu --both-floats --budget 6)
#   TESTS          test files (default: the backend-agreement files)
#   BASE           an earlier tree (a folder) whose bench runs too (BASE_ARGS: its options)
#   SKIP           words among: tests bench base explore render ncu ptx transfer
#   (explore: issue 30's map, drag frame and the map beside the frame off and on, on the phase's
#   backend: scripts/exploration_rows.py; the bench's design_map rows hold alpha held on as well)
#   BACKENDS       the bench's backends (default: the phase's one)
# On a bare host the first phase installs .device/whl into /tmp/site, unpacks .device/gl (and
# PoCL, .device/pocl from scripts/pack_pocl.sh, where carried) and
# keeps Warp's first half (.device/warpA, carried in that call) in /tmp/wp: a later call's tree
# holds only what that call carries, so PHASE=warp (carrying .device/warpB) unpacks Warp from
# both there.
set -uo pipefail
cd "$(dirname "$0")/.."
site=/tmp/site
if [ -d .device/whl ] && [ ! -d "$site/pyopencl" ]; then
  mkdir -p "$site" /tmp/wp
  python3 -m pip install -q --no-index --no-deps --no-compile --target "$site" .device/whl/*.whl
  for f in .device/gl/*.deb; do [ -e "$f" ] && dpkg -x "$f" /; done; ldconfig
fi
if [ -f .device/pocl/pocl.tar.xz ] && [ ! -d "$site/pocl_binary_distribution" ]; then    # scripts/pack_pocl.sh
  mkdir -p "$site" && tar -xJf .device/pocl/pocl.tar.xz -C "$site"       # opencl:pocl:0 on the host's cores
fi
for f in .device/warpA/part.*; do [ -e "$f" ] && mkdir -p /tmp/wp && cp "$f" "/tmp/wp/A_$(basename "$f")"; done
if [ ! -d "$site/warp" ] && ls /tmp/wp/A_part.* .device/warpB/part.* >/dev/null 2>&1; then
  cat /tmp/wp/A_part.* .device/warpB/part.* | xz -d | tar -x -C "$site"
fi
[ -d "$site" ] && export PYTHONPATH="$site${PYTHONPATH:+:$PYTHONPATH}"
[ -e /usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json ] && \
  export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
[ -d .device/fonts ] && export DLAC_FONT_DIR="$PWD/.device/fonts"
export PYTHONPATH=".${PYTHONPATH:+:$PYTHONPATH}" PYTHONUNBUFFERED=1
out=${OUT:-out/gpu}
tmp=$(mktemp -d)
mkdir -p "$out" "$tmp/d"
phase=${PHASE:-opencl}
skip=" ${SKIP:-} "
tests=${TESTS:-tests/test_kernels.py tests/test_c_solve.py tests/test_families.py tests/test_sweep.py tests/test_s_solve_vec.py tests/test_gpu_paths.py}
bench_args=${BENCH_ARGS:---gpu --both-floats --budget 6}
step() { echo "=== $(date +%T) $*"; }
want() { [[ "$skip" != *" $1 "* ]]; }

if [ "$phase" = opencl ]; then
  be=opencl:nvidia:0
  step device
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm,clocks.sm,power.limit,persistence_mode --format=csv
  python3 -c 'import pyopencl as cl; print("pyopencl", cl.VERSION_TEXT); [print("opencl:", p.name, p.version, [(d.name, d.version, d.driver_version, d.max_compute_units, d.max_mem_alloc_size >> 20) for d in p.get_devices()]) for p in cl.get_platforms()]'
  python3 -c 'import sys, numpy; print("python", sys.version.split()[0], "numpy", numpy.__version__)'
  nproc; grep -m1 "model name" /proc/cpuinfo
else
  be=warp:cuda:0
  step device
  python3 -c 'import warp as wp; wp.init(); print("warp", wp.__version__, wp.get_device("cuda:0").name, "arch", wp.get_device("cuda:0").arch, "sms", wp.get_device("cuda:0").sm_count)'
fi
step backends
timeout 120 python3 -m explorer backends
if want tests; then
  step "tests on $be"
  DLAC_TEST_BACKENDS=$be timeout ${TEST_LIMIT:-200} python3 -m pytest -q -p no:cacheprovider $tests > "$tmp/d/tests_$phase.txt" 2>&1
  echo "pytest rc=$?"; cp "$tmp/d/tests_$phase.txt" "$out/"; grep -E "passed|failed|error" "$tmp/d/tests_$phase.txt" | tail -3
  grep -E "^(FAILED|ERROR)" "$tmp/d/tests_$phase.txt" | head -40
fi
if [ "$phase" = opencl ]; then
  want transfer && { step transfer; timeout 60 python3 scripts/gpu_probe.py transfer; }
  want ptx && { step ptx; timeout 120 python3 scripts/gpu_probe.py ptx "$tmp/d/ptx"; }
fi
if want bench; then
  step "bench $be $bench_args"
  timeout ${BENCH_LIMIT:-240} python3 -m explorer bench --json $bench_args --backends "${BACKENDS:-$be}" > "$tmp/d/bench_$phase.json" 2> "$tmp/d/bench_$phase.log"
  echo "bench rc=$?"; cat "$tmp/d/bench_$phase.log"
  cp "$tmp/d/bench_$phase.json" "$out/"
fi
if [ -n "${BASE:-}" ] && want base; then          # the same bench on an earlier tree, for the change
  step "bench (base tree $BASE) $be ${BASE_ARGS:---gpu --both-floats --workloads throughput}"
  (cd "$BASE" && timeout ${BASE_LIMIT:-200} python3 -m explorer bench --json ${BASE_ARGS:---gpu --both-floats --workloads throughput} \
    --backends "$be" > "$tmp/d/bench_base_$phase.json" 2> "$tmp/d/bench_base_$phase.log")
  echo "bench base rc=$?"; cat "$tmp/d/bench_base_$phase.log"
  cp "$tmp/d/bench_base_$phase.json" "$out/"
fi
if want explore; then                              # the map beside the frame: OVERLAP_ON_GPU's measurement
  step "exploration rows on $be"
  timeout ${EXPLORE_LIMIT:-200} python3 scripts/exploration_rows.py "$phase" "$be" map,overlap,frame 2>&1 | grep -v Warning
fi
if [ "$phase" = opencl ] && want render; then
  step render
  timeout 120 python3 -m explorer render scenes/figure11.toml -o "$tmp/d/figure11.png" --size 800x500 && \
  python3 - "$tmp/d/figure11.png" <<'PY'
import sys
sys.path.insert(0, "tests")
from render_support import GOLDEN, differing_share, load_png
share = differing_share(load_png(sys.argv[1]), load_png(GOLDEN / "figure11.png"))
print(f"figure11: share of pixels differing by more than the threshold from the golden image: {share:.5f}")
PY
  cp "$tmp/d/figure11.png" "$out/" 2>/dev/null
fi
if [ "$phase" = warp ] && want ncu; then
  step ncu
  timeout ${NCU_LIMIT:-240} ncu --clock-control none -k 'regex:s_evaluate|s_solve|c_bracket|c_refine|c_evaluate|c_vertices' -c 10 \
    --section SpeedOfLight --section Occupancy --section LaunchStats --section ComputeWorkloadAnalysis \
    --section WarpStateStats --section MemoryWorkloadAnalysis \
    python3 scripts/gpu_probe.py profile warp:cuda:0 > "$tmp/d/ncu_warp.txt" 2>&1
  echo "ncu rc=$?"; grep -E "^  [a-z_]|Duration|Registers Per|Achieved Occupancy|Compute \(SM\) Throughput|Memory Throughput|Local Memory" "$tmp/d/ncu_warp.txt" | head -120
  step resources
  for f in "${WARP_CACHE_PATH:-$HOME/.cache/warp}"/*/wp_kernels.warp.*/*.cubin; do
    echo "$f"; cuobjdump --dump-resource-usage "$f" 2>&1 | grep -E "Function|REG|STACK" | head -80
  done > "$tmp/d/resources.txt" 2>&1
  grep -B1 -E "STACK:[1-9]" "$tmp/d/resources.txt" | head -20
fi
tar czf "$out/details_$phase.tgz" -C "$tmp/d" .
step done
