"""The slab-wise ``.npz`` writer (orbitland_viz/npz.py): what ``np.load`` reads back is
exactly what was written, whatever the layout, dtype or slab size."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from orbitland_viz import npz


def _arrays() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    m = rng.normal(size=(37, 5))
    return {
        "c_order": m,
        "fortran": np.asfortranarray(m),                 # copied slab by slab to C order
        "strided": m[::3, ::2],
        "one_row": m[:1],                                # a leading axis of length 1
        "cube": rng.normal(size=(7, 3, 4)).astype(np.float32),
        "ints": np.arange(-5, 23, dtype=np.int16),
        "flags": rng.random(11) > 0.5,
        "text": np.array(["landed", "missed", "no touchdown"]),
        "scalar": np.array(2.5),
        "zero_d_text": np.array('{"a": 1}'),
        "empty": np.zeros((0, 4)),
        "complex": (m[:, 0] + 1j * m[:, 1]),
    }


@pytest.mark.parametrize("chunk", [1, 24, 64, 1 << 20])
def test_what_is_read_back_is_what_was_written(tmp_path, chunk):
    """Slabs of one byte (one row at a time), of a few rows and of all of them."""
    arrays = _arrays()
    path = tmp_path / "a.npz"
    npz.save(path, arrays, chunk_bytes=chunk)
    with np.load(path, allow_pickle=False) as z:
        assert sorted(z.files) == sorted(arrays)
        for k, a in arrays.items():
            assert z[k].dtype == a.dtype and z[k].shape == a.shape, k
            np.testing.assert_array_equal(z[k], a)


def test_the_file_is_exactly_the_path_given_and_an_open_file_works_too(tmp_path):
    arrays = {"x": np.arange(4.0)}
    path = tmp_path / "RUN.NPZ"
    npz.save(path, arrays)
    assert [p.name for p in tmp_path.iterdir()] == ["RUN.NPZ"]
    buf = io.BytesIO()
    npz.save(buf, arrays)
    with np.load(io.BytesIO(buf.getvalue()), allow_pickle=False) as z:
        np.testing.assert_array_equal(z["x"], arrays["x"])


def test_entries_are_deflated_like_savez_compressed(tmp_path):
    path = tmp_path / "z.npz"
    npz.save(path, {"zeros": np.zeros(100_000)})
    with zipfile.ZipFile(path) as z:
        (info,) = z.infolist()
    assert info.filename == "zeros.npy" and info.compress_type == zipfile.ZIP_DEFLATED
    assert info.compress_size < info.file_size / 100


def test_object_arrays_are_refused_by_name(tmp_path):
    with pytest.raises(TypeError, match=r"^bad: object arrays need pickle"):
        npz.save(tmp_path / "o.npz", {"bad": np.array([{"a": 1}], dtype=object)})


def test_a_slab_holds_about_chunk_bytes_at_a_time(tmp_path):
    """The point of the slabs: a 4 MiB Fortran-order array (copied to C order slab by slab)
    written in 64 KiB slabs allocates a few slabs' worth, not the default 1 MiB ones nor
    the whole array (tracemalloc sees numpy's buffers)."""
    import tracemalloc

    a = np.asfortranarray(np.random.default_rng(1).normal(size=(4096, 128)))
    chunk = 64 << 10
    tracemalloc.start()
    try:
        npz.save(tmp_path / "f.npz", {"f": a}, chunk_bytes=chunk)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 12 * chunk, peak    # ~0.5 MB: a slab, its compressed bytes, zlib's state
    with np.load(tmp_path / "f.npz", allow_pickle=False) as z:
        np.testing.assert_array_equal(z["f"], a)
