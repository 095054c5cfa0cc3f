"""Tiny dependency-free line plots: rasterise polylines into an RGB array and save it as PNG.

Only numpy and zlib are used, so diagnostic scripts can draw plots on machines without
matplotlib. The pieces:

* :func:`encode_png` / :func:`write_png`: an (H, W, 3) ``uint8`` image to PNG bytes / a file
  (8-bit truecolour, one IDAT chunk, filter type 0 on every row);
* :class:`Canvas`: a white RGB image with polyline, rectangle and 5x7 bitmap-number drawing
  in pixel coordinates (x to the right, y down);
* :class:`Axes`: a rectangle of a canvas with data limits, a frame, tick marks with numeric
  labels and :meth:`Axes.plot` for data polylines;
* :func:`plot_panels`: a stack of panels (one :class:`Axes` each) drawn from :class:`Series`.

Example::

    t = np.linspace(0, 1, 200)
    image = plot_panels([[Series(t, np.sin(6 * t)), Series(t, np.cos(6 * t), RED)]])
    write_png("out/waves.png", image)
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "BLACK",
    "BLUE",
    "GREEN",
    "GREY",
    "ORANGE",
    "PALETTE",
    "PURPLE",
    "RED",
    "WHITE",
    "Axes",
    "Canvas",
    "Series",
    "encode_png",
    "nice_ticks",
    "plot_panels",
    "text_width",
    "write_png",
]

Color = tuple[int, int, int]

WHITE: Color = (255, 255, 255)
BLACK: Color = (0, 0, 0)
GREY: Color = (190, 190, 190)
BLUE: Color = (31, 119, 180)
ORANGE: Color = (255, 127, 14)
GREEN: Color = (44, 160, 44)
RED: Color = (214, 39, 40)
PURPLE: Color = (148, 103, 189)
#: Distinct colours for successive series.
PALETTE: tuple[Color, ...] = (BLUE, ORANGE, GREEN, RED, PURPLE, (140, 86, 75), (227, 119, 194))

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# 5x7 glyphs, one string of five '#'/'.' cells per row, top row first.
_GLYPHS: dict[str, tuple[str, ...]] = {
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("####.", "....#", "....#", ".###.", "....#", "....#", "####."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    "e": (".....", ".....", ".###.", "#...#", "#####", "#....", ".###."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    " ": (".....",) * 7,
}
GLYPH_WIDTH = 5
GLYPH_HEIGHT = 7


def _glyph_mask(char: str) -> np.ndarray:
    rows = _GLYPHS[char]
    return np.array([[cell == "#" for cell in row] for row in rows], dtype=bool)


_GLYPH_MASKS = {c: _glyph_mask(c) for c in _GLYPHS}


# ---------------------------------------------------------------------------- PNG
def _as_image(image: np.ndarray) -> np.ndarray:
    """``image`` as a C-contiguous (H, W, 3) uint8 array, else a ValueError/TypeError."""
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"image must have shape (H >= 1, W >= 1, 3), got {arr.shape}")
    if arr.dtype != np.uint8:
        raise TypeError(f"image must be uint8 RGB, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr)


def _chunk(kind: bytes, payload: bytes) -> bytes:
    crc = zlib.crc32(kind + payload) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", crc)


def encode_png(image: np.ndarray, *, compression: int = 6) -> bytes:
    """PNG file bytes of an (H, W, 3) uint8 RGB image."""
    arr = _as_image(image)
    if not 0 <= compression <= 9:
        raise ValueError(f"compression must be in [0, 9], got {compression}")
    height, width = arr.shape[:2]
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    rows = np.empty((height, 1 + 3 * width), dtype=np.uint8)
    rows[:, 0] = 0  # filter type "None" on every scanline
    rows[:, 1:] = arr.reshape(height, 3 * width)
    body = zlib.compress(rows.tobytes(), compression)
    return _PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", body) + _chunk(b"IEND", b"")


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 RGB image to ``path`` as PNG (parent folders are created)."""
    out = Path(path)
    data = encode_png(image)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)
    return out


# ---------------------------------------------------------------------------- canvas
def _check_color(color: Sequence[int], name: str = "color") -> np.ndarray:
    arr = np.asarray(color)
    if arr.shape != (3,) or np.any(arr < 0) or np.any(arr > 255):
        raise ValueError(f"{name} must be three integers in [0, 255], got {color!r}")
    return arr.astype(np.uint8)


class Canvas:
    """An RGB pixel buffer (``pixels``, shape (height, width, 3)) with simple drawing."""

    def __init__(self, width: int, height: int, background: Color = WHITE) -> None:
        if int(width) != width or int(height) != height or width < 1 or height < 1:
            raise ValueError(f"width and height must be positive integers, got {width}x{height}")
        self.width = int(width)
        self.height = int(height)
        self.pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self.pixels[:] = _check_color(background, "background")

    def _set(self, xs: np.ndarray, ys: np.ndarray, color: np.ndarray, clip: tuple) -> None:
        x0, y0, x1, y1 = clip
        keep = (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)
        self.pixels[ys[keep], xs[keep]] = color

    def _clip_box(self, clip: tuple[int, int, int, int] | None) -> tuple[int, int, int, int]:
        box = (0, 0, self.width - 1, self.height - 1)
        if clip is None:
            return box
        return (max(clip[0], 0), max(clip[1], 0), min(clip[2], box[2]), min(clip[3], box[3]))

    def polyline(
        self,
        xs: Sequence[float],
        ys: Sequence[float],
        color: Color = BLACK,
        *,
        thickness: int = 1,
        clip: tuple[int, int, int, int] | None = None,
    ) -> None:
        """Draw connected segments through pixel points (x right, y down); NaN breaks the line.

        ``clip`` = (x_min, y_min, x_max, y_max) restricts drawing to an inclusive pixel box.
        """
        x = np.asarray(xs, dtype=float).reshape(-1)
        y = np.asarray(ys, dtype=float).reshape(-1)
        if x.shape != y.shape:
            raise ValueError(f"xs and ys must have the same length, got {x.size} and {y.size}")
        if thickness < 1:
            raise ValueError(f"thickness must be >= 1, got {thickness}")
        rgb = _check_color(color)
        box = self._clip_box(clip)
        if x.size == 0:
            return
        if x.size == 1:
            px, py = x, y
        else:
            ok = np.isfinite(x[:-1]) & np.isfinite(y[:-1]) & np.isfinite(x[1:]) & np.isfinite(y[1:])
            ax, ay, bx, by = x[:-1][ok], y[:-1][ok], x[1:][ok], y[1:][ok]
            # Keep coordinates in a sane range so far off-canvas data cannot explode the sampling.
            lim = 4.0 * (self.width + self.height)
            ax, bx = np.clip(ax, -lim, lim), np.clip(bx, -lim, lim)
            ay, by = np.clip(ay, -lim, lim), np.clip(by, -lim, lim)
            steps = np.ceil(np.maximum(np.abs(bx - ax), np.abs(by - ay))).astype(int) + 1
            seg = np.repeat(np.arange(steps.size), steps)
            starts = np.cumsum(steps) - steps
            frac = (np.arange(seg.size) - starts[seg]) / np.maximum(steps[seg] - 1, 1)
            px = ax[seg] + frac * (bx[seg] - ax[seg])
            py = ay[seg] + frac * (by[seg] - ay[seg])
        finite = np.isfinite(px) & np.isfinite(py)
        px = np.rint(px[finite]).astype(int)
        py = np.rint(py[finite]).astype(int)
        lo = -((thickness - 1) // 2)
        for dx in range(lo, lo + thickness):
            for dy in range(lo, lo + thickness):
                self._set(px + dx, py + dy, rgb, box)

    def rectangle(self, x0: int, y0: int, x1: int, y1: int, color: Color = BLACK) -> None:
        """Outline of the inclusive pixel box from (x0, y0) to (x1, y1)."""
        self.polyline([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color)

    def fill(self, x0: int, y0: int, x1: int, y1: int, color: Color) -> None:
        """Fill the inclusive pixel box from (x0, y0) to (x1, y1)."""
        bx0, by0, bx1, by1 = self._clip_box((x0, y0, x1, y1))
        if bx0 <= bx1 and by0 <= by1:
            self.pixels[by0 : by1 + 1, bx0 : bx1 + 1] = _check_color(color)

    def text(self, x: int, y: int, text: str, color: Color = BLACK, *, scale: int = 1) -> int:
        """Draw digits, '.', '-', '+', 'e' and spaces with the top-left at (x, y); returns width."""
        unknown = sorted(set(text) - set(_GLYPH_MASKS))
        if unknown:
            raise ValueError(f"text can only hold digits, '.', '-', '+', 'e', ' '; got {unknown}")
        if scale < 1:
            raise ValueError(f"scale must be >= 1, got {scale}")
        rgb = _check_color(color)
        box = self._clip_box(None)
        cursor = int(x)
        for char in text:
            rows, cols = np.nonzero(_GLYPH_MASKS[char])
            for sy in range(scale):
                for sx in range(scale):
                    self._set(cursor + cols * scale + sx, int(y) + rows * scale + sy, rgb, box)
            cursor += (GLYPH_WIDTH + 1) * scale
        return cursor - int(x)


def text_width(text: str, scale: int = 1) -> int:
    """Width in pixels that :meth:`Canvas.text` uses for ``text``."""
    return len(text) * (GLYPH_WIDTH + 1) * scale


# ---------------------------------------------------------------------------- axes
def nice_ticks(low: float, high: float, count: int = 5) -> np.ndarray:
    """About ``count`` round tick values (1, 2 or 5 times a power of ten) inside [low, high]."""
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"low and high must be finite, got {low}, {high}")
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    if high < low:
        low, high = high, low
    span = high - low
    if span == 0:
        return np.array([low])
    raw = span / count
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw)
    first = math.ceil(low / step - 1e-9) * step
    ticks = np.arange(first, high + step * 1e-9, step)
    return np.round(ticks / step) * step


def _format_tick(value: float, step: float) -> str:
    if value == 0:
        return "0"
    decimals = max(0, -math.floor(math.log10(step) + 1e-12)) if step > 0 else 0
    if abs(value) >= 1e5 or (decimals > 4):
        return f"{value:.1e}"
    return f"{value:.{decimals}f}"


class Axes:
    """A plotting rectangle on a canvas mapping data (x, y) to pixels, y up."""

    def __init__(
        self,
        canvas: Canvas,
        box: tuple[int, int, int, int],
        xlim: tuple[float, float],
        ylim: tuple[float, float],
    ) -> None:
        x0, y0, x1, y1 = (int(v) for v in box)
        if not (0 <= x0 < x1 < canvas.width and 0 <= y0 < y1 < canvas.height):
            raise ValueError(f"box must be (x0, y0, x1, y1) inside the canvas, got {box}")
        self.canvas = canvas
        self.box = (x0, y0, x1, y1)
        self.xlim = self._limits(xlim, "xlim")
        self.ylim = self._limits(ylim, "ylim")

    @staticmethod
    def _limits(lim: tuple[float, float], name: str) -> tuple[float, float]:
        lo, hi = (float(v) for v in lim)
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            raise ValueError(f"{name} must be finite (low, high) with low <= high, got {lim}")
        if hi == lo:
            pad = max(abs(lo) * 0.05, 1e-9)
            lo, hi = lo - pad, hi + pad
        return lo, hi

    def to_pixels(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (float) of data points."""
        x0, y0, x1, y1 = self.box
        (xa, xb), (ya, yb) = self.xlim, self.ylim
        px = x0 + (np.asarray(x, dtype=float) - xa) / (xb - xa) * (x1 - x0)
        py = y1 - (np.asarray(y, dtype=float) - ya) / (yb - ya) * (y1 - y0)
        return px, py

    def plot(self, x, y, color: Color = BLUE, *, thickness: int = 1) -> None:
        """Draw a data polyline, clipped to the axes box."""
        px, py = self.to_pixels(x, y)
        self.canvas.polyline(px, py, color, thickness=thickness, clip=self.box)

    def hline(self, y: float, color: Color = GREY) -> None:
        """Horizontal line across the box at data height ``y``."""
        self.plot(list(self.xlim), [y, y], color)

    def frame(self, *, xticks: int = 6, yticks: int = 4, labels: bool = True) -> None:
        """Draw the box, tick marks on the left and bottom edges and numeric labels."""
        canvas = self.canvas
        x0, y0, x1, y1 = self.box
        canvas.rectangle(x0, y0, x1, y1, BLACK)
        xs = nice_ticks(*self.xlim, xticks)
        ys = nice_ticks(*self.ylim, yticks)
        xstep = float(xs[1] - xs[0]) if xs.size > 1 else 1.0
        ystep = float(ys[1] - ys[0]) if ys.size > 1 else 1.0
        px, _ = self.to_pixels(xs, np.zeros_like(xs))
        _, py = self.to_pixels(np.zeros_like(ys), ys)
        for value, p in zip(xs, np.rint(px).astype(int), strict=True):
            canvas.polyline([p, p], [y1, y1 + 4], BLACK)
            if labels:
                label = _format_tick(float(value), xstep)
                canvas.text(p - text_width(label) // 2, y1 + 7, label)
        for value, p in zip(ys, np.rint(py).astype(int), strict=True):
            canvas.polyline([x0 - 4, x0], [p, p], BLACK)
            if labels:
                label = _format_tick(float(value), ystep)
                canvas.text(x0 - 6 - text_width(label), p - GLYPH_HEIGHT // 2, label)


# ---------------------------------------------------------------------------- panels
@dataclass
class Series:
    """One polyline of a panel: x and y data and a colour."""

    x: np.ndarray
    y: np.ndarray
    color: Color = BLUE
    thickness: int = 1

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float).reshape(-1)
        self.y = np.asarray(self.y, dtype=float).reshape(-1)
        if self.x.shape != self.y.shape:
            raise ValueError(f"x and y must have the same length, got {self.x.size}, {self.y.size}")


def _data_limits(series: Sequence[Series], axis: str) -> tuple[float, float]:
    values = [getattr(s, axis)[np.isfinite(getattr(s, axis))] for s in series]
    values = [v for v in values if v.size]
    if not values:
        return (0.0, 1.0)
    lo = min(float(v.min()) for v in values)
    hi = max(float(v.max()) for v in values)
    if axis == "y":
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(lo) * 0.05, 1e-6)
        lo, hi = lo - pad, hi + pad
    return lo, hi


def plot_panels(
    panels: Sequence[Sequence[Series]],
    *,
    width: int = 900,
    panel_height: int = 140,
    margin_left: int = 60,
    margin_right: int = 12,
    gap: int = 22,
    zero_line: bool = True,
    ylims: Sequence[tuple[float, float] | None] | None = None,
) -> np.ndarray:
    """Stack one axes per panel (shared x range) and return the RGB image."""
    if not panels:
        raise ValueError("panels must hold at least one panel")
    if ylims is not None and len(ylims) != len(panels):
        raise ValueError(f"ylims must have one entry per panel ({len(panels)}), got {len(ylims)}")
    all_series = [s for panel in panels for s in panel]
    xlim = _data_limits(all_series, "x")
    height = gap + len(panels) * (panel_height + gap)
    canvas = Canvas(width, height)
    for i, panel in enumerate(panels):
        top = gap // 2 + i * (panel_height + gap)
        box = (margin_left, top, width - margin_right, top + panel_height)
        ylim = ylims[i] if ylims is not None and ylims[i] is not None else None
        axes = Axes(canvas, box, xlim, ylim or _data_limits(panel, "y"))
        if zero_line and axes.ylim[0] < 0 < axes.ylim[1]:
            axes.hline(0.0)
        for series in panel:
            axes.plot(series.x, series.y, series.color, thickness=series.thickness)
        axes.frame(labels=True)
    return canvas.pixels
