"""Writing ``.npz`` files one slab at a time.

``np.savez_compressed`` hands each array to ``numpy.lib.format.write_array``, which copies
it through 16 MiB buffers, and the compressor returns a third copy: a run's export held
~64 MB beyond the run itself whatever its length. Here each array goes into its zip entry
as views of about :data:`CHUNK_BYTES` of leading-axis rows, so the export holds one
slab's compressed output at a time. The file is an ordinary ``.npz`` (format 1.0 headers,
C order, deflate), loaded by ``np.load(..., allow_pickle=False)``.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import BinaryIO

import numpy as np

#: Bytes of one array written per call to the compressor.
CHUNK_BYTES = 1 << 20


def save(file: str | Path | BinaryIO, arrays: Mapping[str, np.ndarray],
         chunk_bytes: int | None = None) -> None:
    """Write ``arrays`` as ``<name>.npy`` entries of a compressed ``.npz``: exactly at the
    path ``file`` (numpy would append ``.npz`` to e.g. ``RUN.NPZ``), or into an open binary
    file. Object arrays are refused, so the file never needs pickle to load."""
    chunk = CHUNK_BYTES if chunk_bytes is None else chunk_bytes
    if hasattr(file, "write"):
        _write(file, arrays, chunk)
        return
    with open(file, "wb") as f:
        _write(f, arrays, chunk)


def _write(f: BinaryIO, arrays: Mapping[str, np.ndarray], chunk: int) -> None:
    with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, value in arrays.items():
            a = np.asanyarray(value)
            if a.dtype.hasobject:
                raise TypeError(f"{name}: object arrays need pickle; not written")
            header = {"descr": np.lib.format.dtype_to_descr(a.dtype),
                      "fortran_order": False, "shape": a.shape}
            with z.open(f"{name}.npy", "w", force_zip64=True) as entry:
                np.lib.format.write_array_header_1_0(entry, header)
                for slab in _slabs(a, chunk):
                    entry.write(slab)


def _slabs(a: np.ndarray, chunk: int):
    """The bytes of ``a`` in C order, as memoryviews of whole leading-axis rows (copied
    only where ``a`` is not C-contiguous, one slab at a time)."""
    if a.ndim == 0 or a.size == 0:
        yield a.tobytes()
        return
    rows = max(1, chunk // max(1, a[0].nbytes))
    for i in range(0, a.shape[0], rows):
        yield np.ascontiguousarray(a[i:i + rows]).reshape(-1).view(np.uint8).data
