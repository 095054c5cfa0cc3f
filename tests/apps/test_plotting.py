"""Tests for apps.plotting: valid PNG bytes, and lines land on the expected pixels."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from mj_manipulator.apps.plotting import (
    BLACK,
    BLUE,
    RED,
    WHITE,
    Axes,
    Canvas,
    Series,
    encode_png,
    nice_ticks,
    plot_panels,
    text_width,
    write_png,
)


def _chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """Split PNG bytes into (type, payload) chunks, checking every CRC."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    out, pos = [], 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        payload = data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + payload) & 0xFFFFFFFF, f"bad CRC on {kind!r}"
        out.append((kind, payload))
        pos += 12 + length
    return out


def _decode(data: bytes) -> np.ndarray:
    """Decode the 8-bit RGB, filter-0 PNGs that encode_png writes."""
    chunks = _chunks(data)
    kinds = [k for k, _ in chunks]
    assert kinds[0] == b"IHDR" and kinds[-1] == b"IEND"
    width, height, depth, colour, comp, filt, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    assert (depth, colour, comp, filt, interlace) == (8, 2, 0, 0, 0)
    raw = zlib.decompress(b"".join(p for k, p in chunks if k == b"IDAT"))
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(height, 1 + 3 * width)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(height, width, 3)


def test_png_round_trips_random_image():
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, size=(13, 29, 3), dtype=np.uint8)
    data = encode_png(image)
    ihdr = _chunks(data)[0][1]
    assert struct.unpack(">II", ihdr[:8]) == (29, 13)
    np.testing.assert_array_equal(_decode(data), image)


def test_write_png_creates_parent_folders(tmp_path):
    image = np.zeros((4, 5, 3), dtype=np.uint8)
    path = write_png(tmp_path / "a" / "b" / "x.png", image)
    assert path.read_bytes() == encode_png(image)


@pytest.mark.parametrize(
    ("image", "error"),
    [
        (np.zeros((4, 5), dtype=np.uint8), ValueError),
        (np.zeros((4, 5, 4), dtype=np.uint8), ValueError),
        (np.zeros((0, 5, 3), dtype=np.uint8), ValueError),
        (np.zeros((4, 5, 3), dtype=float), TypeError),
    ],
)
def test_encode_png_rejects_bad_images(image, error):
    with pytest.raises(error, match="image"):
        encode_png(image)


def test_horizontal_and_vertical_lines_hit_exact_pixels():
    canvas = Canvas(20, 10)
    canvas.polyline([2, 17], [4, 4], RED)
    canvas.polyline([9, 9], [1, 8], BLUE)
    red = np.all(canvas.pixels == RED, axis=2)
    blue = np.all(canvas.pixels == BLUE, axis=2)
    assert set(np.flatnonzero(red[4])) == set(range(2, 18)) - {9}
    assert blue[1:9, 9].all() and blue.sum() == 8
    assert red.sum() + blue.sum() == 16 + 8 - 1


def test_diagonal_line_is_connected_and_stays_on_the_segment():
    canvas = Canvas(50, 40)
    canvas.polyline([3, 45], [35, 5], BLACK)
    ys, xs = np.nonzero(np.all(canvas.pixels == BLACK, axis=2))
    # One pixel per column (the line is x-major) and each within half a pixel of the segment.
    assert sorted(xs.tolist()) == list(range(3, 46))
    expected = 35 + (xs - 3) * (5 - 35) / (45 - 3)
    assert np.max(np.abs(ys - expected)) <= 0.5 + 1e-9


def test_nan_breaks_a_polyline_and_clip_box_is_respected():
    canvas = Canvas(30, 10)
    canvas.polyline([0, 10, np.nan, 20, 29], [5, 5, 5, 5, 5], RED, clip=(0, 0, 24, 9))
    row = np.all(canvas.pixels[5] == RED, axis=1)
    assert row[:11].all() and not row[11:20].any() and row[20:25].all() and not row[25:].any()


def test_thickness_widens_the_line():
    canvas = Canvas(20, 20)
    canvas.polyline([2, 17], [10, 10], RED, thickness=3)
    red = np.all(canvas.pixels == RED, axis=2)
    # A square 3x3 brush: three rows, and one extra column at each end.
    assert red[9:12, 1:19].all() and red.sum() == 3 * 18


def test_axes_map_data_corners_to_box_corners_and_clip():
    canvas = Canvas(120, 80)
    axes = Axes(canvas, (10, 5, 110, 65), xlim=(0.0, 2.0), ylim=(-1.0, 1.0))
    px, py = axes.to_pixels([0.0, 2.0, 1.0], [-1.0, 1.0, 0.0])
    np.testing.assert_allclose(px, [10, 110, 60])
    np.testing.assert_allclose(py, [65, 5, 35])
    axes.plot([0.0, 4.0], [0.0, 0.0], RED)  # runs off the right edge
    red = np.all(canvas.pixels == RED, axis=2)
    assert red[35, 10:111].all() and not red[:, 111:].any()


def test_digits_render_inside_their_cell():
    canvas = Canvas(40, 12)
    width = canvas.text(1, 2, "-1.5")
    assert width == text_width("-1.5") == 24
    ink = np.argwhere(np.all(canvas.pixels == BLACK, axis=2))
    assert ink[:, 0].min() >= 2 and ink[:, 0].max() <= 8
    assert ink[:, 1].min() >= 1 and ink[:, 1].max() < 1 + width
    with pytest.raises(ValueError, match="text"):
        canvas.text(0, 0, "x=1")


def test_nice_ticks_are_round_and_inside_the_range():
    np.testing.assert_allclose(nice_ticks(0.0, 1.0, 5), [0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    np.testing.assert_allclose(nice_ticks(-0.013, 0.021, 4), [-0.01, 0.0, 0.01, 0.02])
    ticks = nice_ticks(3.7, 912.0, 6)
    assert ticks[0] >= 3.7 and ticks[-1] <= 912.0 and np.allclose(np.diff(ticks), 200.0)


def test_plot_panels_draws_each_series_in_its_panel():
    t = np.linspace(0.0, 1.0, 50)
    image = plot_panels(
        [[Series(t, np.full_like(t, 0.5), RED)], [Series(t, t, BLUE)]],
        width=300,
        panel_height=100,
        ylims=[(0.0, 1.0), (0.0, 1.0)],
    )
    assert image.shape == (22 + 2 * (100 + 22), 300, 3)
    red_rows = np.unique(np.nonzero(np.all(image == RED, axis=2))[0])
    blue_rows = np.unique(np.nonzero(np.all(image == BLUE, axis=2))[0])
    # Panel 0 spans rows 11..111: y = 0.5 sits at its middle row; the ramp fills panel 1.
    assert red_rows.tolist() == [61]
    assert blue_rows.min() >= 133 and blue_rows.max() <= 233 and blue_rows.size > 90
    assert np.all(image[0, :] == WHITE)
    np.testing.assert_array_equal(_decode(encode_png(image)), image)


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="width and height"):
        Canvas(0, 10)
    with pytest.raises(ValueError, match="xs and ys"):
        Canvas(5, 5).polyline([0, 1], [0])
    with pytest.raises(ValueError, match="color"):
        Canvas(5, 5).polyline([0, 1], [0, 1], (300, 0, 0))
    with pytest.raises(ValueError, match="box"):
        Axes(Canvas(5, 5), (0, 0, 10, 4), (0, 1), (0, 1))
    with pytest.raises(ValueError, match="ylim"):
        Axes(Canvas(50, 50), (1, 1, 40, 40), (0, 1), (1, 0))
    with pytest.raises(ValueError, match="panels"):
        plot_panels([])
