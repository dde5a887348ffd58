#!/usr/bin/env bash
# `dlac sweep` end to end, whole processes timed side by side on one host (the path users run):
# the bench's S scene of ${S_PROBLEMS:-1000000} problems (N = 39) and C scene of
# ${C_CURVES:-100000} curves (N = 300), on each backend named (default: opencl:nvidia:0
# opencl:pocl:0).  Prints seconds, peak memory and rows per run; files under ${OUT:-out/gpu}.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out/gpu}; mkdir -p "$out"
export PYTHONPATH=".:${PYTHONPATH:-}"
py=${PYTHON:-python3}
tmp=$(mktemp -d)
"$py" - "$tmp" "${S_PROBLEMS:-1000000}" "${C_CURVES:-100000}" <<'PY'
import sys
from pathlib import Path
from explorer.bench.workloads import sweep_scene_text
Path(sys.argv[1], "S.toml").write_text(sweep_scene_text(int(sys.argv[2]), "S"))
Path(sys.argv[1], "C.toml").write_text(sweep_scene_text(int(sys.argv[3]), "C"))
PY
for shape in S C; do
  for be in "${@:-opencl:nvidia:0 opencl:pocl:0}"; do
    for b in $be; do
      t0=$(date +%s%N)
      /usr/bin/time -f "%M" -o "$tmp/mem" timeout "${SWEEP_LIMIT:-120}" "$py" -m explorer sweep "$tmp/$shape.toml" \
        -o "$tmp/out.parquet" --backend "$b" --quiet > "$tmp/log" 2>&1
      rc=$?; t1=$(date +%s%N); ms=$(( (t1 - t0) / 1000000 ))
      rows=$("$py" -c "import pyarrow.parquet as pq, sys; print(pq.read_metadata(sys.argv[1]).num_rows)" "$tmp/out.parquet" 2>/dev/null)
      printf "e2e %s %-16s rc=%s %d.%03d s peak %s KiB rows %s\n" "$shape" "$b" "$rc" $((ms / 1000)) $((ms % 1000)) "$(tail -1 "$tmp/mem")" "$rows" \
        | tee -a "$out/e2e.txt"
      [ "$rc" = 0 ] || tail -3 "$tmp/log"
      rm -f "$tmp/out.parquet"
    done
  done
done
