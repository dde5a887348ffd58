"""Arrow arrays from numpy buffers, without per-row Python (the sweep's tables).

pa.array() asks every object it is given whether it is a pandas one, which imports pandas
(0.2-0.7 s) where it is installed; Array.from_buffers takes numpy's memory as it is.  Masks
are numpy bool arrays (True: null), packed into Arrow's validity bitmap.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa

_NUMPY = {pa.float64(): np.float64, pa.float32(): np.float32, pa.int64(): np.int64, pa.int32(): np.int32,
          pa.int8(): np.int8}


def _validity(mask, length: int):
    if mask is None:
        return None, 0
    valid = ~np.asarray(mask, bool)
    return pa.py_buffer(np.packbits(valid, bitorder="little")), int(length - np.count_nonzero(valid))


def numeric(values, typ: pa.DataType, mask=None) -> pa.Array:
    """A numeric Arrow array of type typ over the values (cast to its numpy type), null where mask."""
    a = np.ascontiguousarray(values, _NUMPY[typ])
    valid, nulls = _validity(mask, len(a))
    return pa.Array.from_buffers(typ, len(a), [valid, pa.py_buffer(a)], null_count=nulls)


def boolean(values) -> pa.Array:
    v = np.asarray(values, bool)
    return pa.Array.from_buffers(pa.bool_(), len(v), [None, pa.py_buffer(np.packbits(v, bitorder="little"))])


def strings(values) -> pa.Array:
    """A string array of a few values (dictionaries: built once)."""
    values = list(values)
    return take_strings(np.arange(len(values)), values)


def dictionary(codes, values: pa.Array, index=pa.int8(), mask=None) -> pa.DictionaryArray:
    """codes into the dictionary `values` (a strings() array), null where mask."""
    return pa.DictionaryArray.from_arrays(numeric(codes, index, mask), values)


def values(array: pa.Array) -> np.ndarray:
    """A numeric or boolean array's values as numpy (nulls read as whatever their slots hold),
    from its buffers (Array.to_numpy would import pandas where it is installed)."""
    if pa.types.is_dictionary(array.type):
        array = array.indices
    buf = array.buffers()[1]
    if pa.types.is_boolean(array.type):
        bits = np.unpackbits(np.frombuffer(buf, np.uint8), bitorder="little")
        return bits[array.offset:array.offset + len(array)].astype(bool)
    return np.frombuffer(buf, _NUMPY[array.type])[array.offset:array.offset + len(array)]


def take_strings(codes, texts, mask=None) -> pa.Array:
    """A string array whose row i is texts[codes[i]] (null where mask): the bytes gathered in
    numpy (DictionaryArray.cast(string) would import pyarrow.compute, 0.2 s)."""
    codes = np.asarray(codes, np.int64)
    enc = [str(t).encode() for t in texts]
    lens = np.array([len(e) for e in enc] + [0], np.int64)
    starts = np.concatenate([[0], np.cumsum(lens[:-1])]).astype(np.int64)
    null = np.zeros(len(codes), bool) if mask is None else np.asarray(mask, bool)
    c = np.where(null, len(enc), codes)
    L = lens[c]
    offsets = np.zeros(len(codes) + 1, np.int32)
    np.cumsum(L, out=offsets[1:])
    blob = np.frombuffer(b"".join(enc) or b"\0", np.uint8)
    if offsets[-1]:
        idx = np.repeat(starts[c] - offsets[:-1], L) + np.arange(int(offsets[-1]))     # a null row: L = 0
        data = blob[idx]
    else:                                       # every row empty or null (unnamed problems)
        data = blob[:0].copy()
    valid, nulls = _validity(mask, len(codes))
    return pa.Array.from_buffers(pa.string(), len(codes), [valid, pa.py_buffer(offsets), pa.py_buffer(data)],
                                 null_count=nulls)
