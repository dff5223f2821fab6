"""orbitland_viz.testing's golden-image comparison on images with known differences.

A synthetic "render" (a shaded background, a dark bar, a coloured disc with anti-aliased
edges) against itself, against copies shifted by whole pixels, and against copies with one
thing changed. The colour conversion is held to published CIELAB values.
"""

from __future__ import annotations

import numpy as np
import pytest

from orbitland_viz.testing import assert_image_close, image_difference
from orbitland_viz.testing.images import decode_png, encode_png_rgb, to_lab

H, W = 120, 160


def render(dx: int = 0, dy: int = 0, disc_rgb=(200, 30, 30), bar: bool = True) -> np.ndarray:
    """The test picture, its content moved by (dx, dy) px."""
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    img = np.empty((H, W, 3))
    img[...] = (235 - 0.2 * yy)[..., None]                 # a soft vertical gradient
    if bar:
        img[(yy >= 20 + dy) & (yy < 30 + dy) & (xx >= 10 + dx) & (xx < 150 + dx)] = (40, 40, 40)
    r = np.hypot(xx - (80 + dx), yy - (70 + dy))
    cover = np.clip(25.5 - r, 0.0, 1.0)[..., None]          # one pixel of anti-aliasing
    img = img * (1 - cover) + np.asarray(disc_rgb, float) * cover
    return np.round(img).astype(np.uint8)


def png(img: np.ndarray) -> bytes:
    return encode_png_rgb(img)


@pytest.fixture
def golden(tmp_path):
    path = tmp_path / "golden" / "frame.png"
    path.parent.mkdir()
    path.write_bytes(png(render()))
    return path


def test_lab_matches_published_values():
    lab = to_lab(np.array([[255, 255, 255], [0, 0, 0], [255, 0, 0], [0, 128, 0]], np.uint8))
    np.testing.assert_allclose(lab[0], [100.0, 0.0, 0.0], atol=0.01)
    np.testing.assert_allclose(lab[1], [0.0, 0.0, 0.0], atol=0.01)
    np.testing.assert_allclose(lab[2], [53.24, 80.09, 67.20], atol=0.02)   # sRGB red
    np.testing.assert_allclose(lab[3], [46.23, -51.70, 49.90], atol=0.05)  # HTML "green"


def test_png_round_trip():
    img = render()
    np.testing.assert_array_equal(decode_png(png(img)), img)


def test_identical_image_passes_with_zero_difference(golden, tmp_path):
    diff = assert_image_close(png(render()), golden, out_dir=tmp_path / "out")
    assert diff.pixels == 0 and diff.fraction == 0.0 and diff.max_delta_e == 0.0
    assert not (tmp_path / "out").exists()  # nothing written when it passes


def test_a_one_pixel_shift_is_within_the_shift_allowance(golden, tmp_path):
    shifted = png(render(dx=1, dy=-1))
    assert image_difference(shifted, golden.read_bytes(), shift=1).pixels == 0
    assert_image_close(shifted, golden, out_dir=tmp_path)
    # without the allowance the bar's and the disc's edges differ
    strict = image_difference(shifted, golden.read_bytes(), shift=0)
    assert strict.pixels > 200
    with pytest.raises(AssertionError, match="within 0 px"):
        assert_image_close(shifted, golden, shift=0, out_dir=tmp_path)


def test_a_larger_shift_fails_and_the_diff_marks_the_moved_edges(golden, tmp_path):
    moved = render(dx=6)
    with pytest.raises(AssertionError) as err:
        assert_image_close(png(moved), golden, out_dir=tmp_path)
    diff_path, actual_path = tmp_path / "frame.diff.png", tmp_path / "frame.actual.png"
    assert str(diff_path) in str(err.value) and str(actual_path) in str(err.value)
    np.testing.assert_array_equal(decode_png(actual_path.read_bytes()), moved)
    red = (decode_png(diff_path.read_bytes()) == (230, 0, 0)).all(axis=-1)
    # the marked pixels are those whose colour changed, minus nothing outside them
    changed = (np.abs(moved.astype(int) - render().astype(int)).max(axis=-1) > 30)
    assert red.any() and not (red & ~changed).any()
    assert red[:, :5].sum() == 0  # the untouched left margin is not marked


def test_a_changed_colour_fails_with_the_measure_stated(golden, tmp_path):
    recoloured = png(render(disc_rgb=(30, 30, 200)))
    with pytest.raises(AssertionError) as err:
        assert_image_close(recoloured, golden, out_dir=tmp_path)
    text = str(err.value)
    d = image_difference(recoloured, golden.read_bytes())
    disc = np.pi * 25.5 ** 2 / (H * W)
    assert d.fraction == pytest.approx(disc, rel=0.08)   # the disc, and only it
    assert f"{d.pixels} pixels" in text and "ΔE*ab 10" in text and "tolerance 0.200 %" in text


def test_a_missing_node_fails_and_a_small_one_is_within_the_tolerance(golden, tmp_path):
    with pytest.raises(AssertionError, match="differs from"):
        assert_image_close(png(render(bar=False)), golden, out_dir=tmp_path)
    speck = render()
    speck[100:104, 100:104] = (0, 0, 0)  # 16 px, 0.08 % of the picture
    assert assert_image_close(png(speck), golden, out_dir=tmp_path).pixels == 16
    with pytest.raises(AssertionError):
        assert_image_close(png(speck), golden, tolerance=0.0005, out_dir=tmp_path)


def test_the_diff_is_written_beside_the_calling_test_by_default(golden, monkeypatch,
                                                                 tmp_path):
    import orbitland_viz.testing.images as images

    here = tmp_path / "caller"
    monkeypatch.setattr(images, "_caller_dir", lambda: here)
    with pytest.raises(AssertionError):
        assert_image_close(png(render(dx=8)), golden)
    assert (here / "frame.diff.png").is_file()
    # and the real lookup finds this very file's folder
    monkeypatch.undo()
    from pathlib import Path

    assert images._caller_dir() == Path(__file__).resolve().parent


def test_missing_golden_and_size_mismatch_say_so(tmp_path):
    with pytest.raises(AssertionError, match=r"no golden image at .*actual image is"):
        assert_image_close(png(render()), tmp_path / "none.png", out_dir=tmp_path)
    assert (tmp_path / "none.actual.png").is_file()
    small = tmp_path / "small.png"
    small.write_bytes(png(render()[:60]))
    with pytest.raises(AssertionError, match="160x120 image against the 160x60 golden"):
        assert_image_close(png(render()), small, out_dir=tmp_path)
