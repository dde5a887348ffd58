#!/usr/bin/env bash
# Set up dlac-explorer on a fresh Debian machine: the system packages for offscreen GL (EGL on
# Mesa llvmpipe), the live viewer (Xvfb) and Debian's PoCL (an OpenCL CPU driver built for this
# CPU's vector units, beside the PyPI one that pyopencl[pocl] brings), then a virtual environment .venv holding the
# project (editable) with its test extra (which holds every other one).  Safe to run again: it only installs
# what is missing and reinstalls the project when pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."

pkgs=(xvfb xauth libegl1 libgl1-mesa-dri libegl-mesa0 libglx-mesa0 fonts-dejavu-core
      ocl-icd-libopencl1 pocl-opencl-icd)
python3 -c 'import ensurepip' 2>/dev/null || pkgs+=(python3-venv)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
  echo "setup: installing ${missing[*]}" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
stamp=$(sha256sum pyproject.toml | cut -c1-16)
if [ "$(cat .venv/.dlac-installed 2>/dev/null)" != "$stamp" ]; then
  echo "setup: installing dlac-explorer into .venv" >&2
  # pip itself only when older than the editable installs of pyproject.toml need (PEP 660, pip 21.3):
  # the upgrade is 6 s of a fresh clone's set-up
  .venv/bin/python -c 'import sys, pip; sys.exit(tuple(map(int, pip.__version__.split(".")[:2])) < (21, 3))' \
    || .venv/bin/python -m pip install -q --upgrade pip
  # uv (PyPI) installs the same versions as pip in a third of the time (parallel downloads and
  # unpacking, the bytecode compiled on every core: 23 s against 60 s on a fresh clone of 2 cores);
  # pip where uv cannot be had or fails
  if .venv/bin/python -m pip install -q uv 2>/dev/null \
     && .venv/bin/uv pip install -q --python .venv/bin/python --compile-bytecode -e ".[test]"; then :
  else
    .venv/bin/python -m pip install -q -e ".[test]"
  fi
  echo "$stamp" > .venv/.dlac-installed
fi
# the project's bytecode, once: with PYTHONDONTWRITEBYTECODE set (as in some CI and tool environments) every
# Python process - each test's `dlac` subprocess and Dask worker - would compile the package again from source
.venv/bin/python -m compileall -q -j 0 explorer kernels >/dev/null
