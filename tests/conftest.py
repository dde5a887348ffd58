"""One fixture over every backend usable here (ids = backend ids); DLAC_TEST_BACKENDS=a,b narrows it."""
from __future__ import annotations

import os

import pytest

from kernels import available_backends, get_backend


def _names() -> list[str]:
    names = available_backends()
    wanted = os.environ.get("DLAC_TEST_BACKENDS")
    if wanted:
        names = [n for n in names if n in {w.strip() for w in wanted.split(",")}]
    return names


BACKENDS = _names()
DEVICE_BACKENDS = [n for n in BACKENDS if n != "numpy"]


@pytest.fixture(params=BACKENDS, ids=BACKENDS, scope="session")
def backend(request):
    """Every backend, float64."""
    return get_backend(request.param)


@pytest.fixture(params=DEVICE_BACKENDS, ids=DEVICE_BACKENDS, scope="session")
def backend32(request):
    """Every backend that has a float32 mode."""
    return get_backend(request.param, float32=True)


@pytest.fixture(scope="session")
def numpy_backend():
    return get_backend("numpy")
