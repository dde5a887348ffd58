#!/usr/bin/env bash
# PoCL for the GPU host (whose OpenCL has the GPU only): the pocl-binary-distribution wheel that
# pyopencl[pocl] brings, its kernel libraries for AVX-512 and AVX2 only, as .device/pocl/pocl.tar.xz
# (29 MB, within a run's 64 MiB beside .device/whl, .device/gl and .device/fonts).  The GPU host
# then has opencl:pocl:0 on its own cores, as a user's `pip install dlac-explorer[opencl]` gives:
# `scripts/gpu_session.sh` unpacks it into /tmp/site.  Usage: bash scripts/pack_pocl.sh
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p .device/pocl
tmp=$(mktemp -d)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d "$tmp" "pocl-binary-distribution==${POCL_VERSION:-3.0}"
(cd "$tmp" && python3 -m zipfile -e pocl_binary_distribution-*.whl x \
   && find x -name 'kernel-x86_64-*.bc' ! -name '*avx512.bc' ! -name '*-avx2.bc' -delete \
   && tar -C x -cf - . | xz -T0 -6 > pocl.tar.xz)
mv "$tmp/pocl.tar.xz" .device/pocl/pocl.tar.xz
rm -rf "$tmp"
du -sh .device/pocl/pocl.tar.xz
