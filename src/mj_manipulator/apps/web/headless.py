"""Drive the web UI from a headless Chromium (Playwright): tests, benchmarks, screenshots.

Uses the system Chromium (``/usr/bin/chromium`` on Debian, or ``$MJ_CHROMIUM``) through
Playwright's ``executable_path``: no browser download. WebGL runs on SwiftShader, so the
page draws without a GPU. :class:`HeadlessBrowser` opens pages with a fresh profile and an
optional probe that times the websocket frames the page receives, and
:func:`project` maps a world point to the pixel where a connected client draws it.
Needs the ``playwright`` package (dev extra) and, for screenshots as arrays, Pillow.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.core.transforms import quat_to_matrix

#: Flags for a headless Chromium without GPU, network chatter or first-run UI.
CHROMIUM_ARGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
VIEWPORT = {"width": 1280, "height": 800}

#: Clicks the close button of the "Software WebGL rendering detected" notice.
CLOSE_NOTICE_SCRIPT = """() => {
  for (const el of document.querySelectorAll("div")) {
    if (!(el.textContent || "").startsWith("Software WebGL rendering detected")) continue;
    for (let node = el; node; node = node.parentElement) {
      const button = node.querySelector("button");
      if (button) { button.click(); return true; }
    }
  }
  return false;
}"""

#: Frames the page renders in ``ms`` milliseconds, per second.
RAF_RATE_SCRIPT = """(ms) => new Promise((done) => {
  let n = 0; const t0 = performance.now();
  const step = () => { n += 1;
    if (performance.now() - t0 < ms) requestAnimationFrame(step);
    else done(n * 1000 / (performance.now() - t0)); };
  requestAnimationFrame(step);
})"""


def find_chromium() -> str | None:
    """Path of a Chromium executable: ``$MJ_CHROMIUM``, ``/usr/bin/chromium`` or on PATH."""
    candidates = [os.environ.get("MJ_CHROMIUM"), "/usr/bin/chromium"]
    candidates += [shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")]
    for path in candidates:
        if path and Path(path).is_file() and os.access(path, os.X_OK):
            return path
    return None


def project(camera: Any, point: np.ndarray) -> np.ndarray:
    """Pixel (x, y) where a client whose camera is ``camera`` draws world ``point``.

    ``camera`` is a viser ``CameraHandle`` (``client.camera``): OpenCV convention (+z
    forward, +y down), vertical field of view ``fov``, image ``image_width`` x ``image_height``.
    """
    R = quat_to_matrix(np.asarray(camera.wxyz, dtype=float))
    p = R.T @ (np.asarray(point, dtype=float) - np.asarray(camera.position, dtype=float))
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    return np.array(
        [0.5 * camera.image_width + f * p[0] / p[2], 0.5 * camera.image_height + f * p[1] / p[2]]
    )


def png_to_array(png: bytes) -> np.ndarray:
    """An (H, W, 3) uint8 array of a PNG image."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def distinct_colours(image: np.ndarray) -> int:
    """Number of distinct RGB colours in an (H, W, 3) image."""
    flat = image.reshape(-1, 3).astype(np.int64)
    return len(np.unique(flat[:, 0] << 16 | flat[:, 1] << 8 | flat[:, 2]))


def magenta_pixels(image: np.ndarray) -> int:
    """Pixels that are clearly magenta (a shaded (255, 0, 255) surface)."""
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((r > 120) & (b > 120) & (g < 0.45 * np.minimum(r, b))))


class HeadlessBrowser:
    """A headless Chromium with one page; use as a context manager.

    With ``probe`` every websocket frame the page receives is timed (``frame_times``,
    ``perf_counter`` seconds), so the update rate seen by the browser can be measured.
    """

    def __init__(
        self,
        executable: str | None = None,
        *,
        probe: bool = True,
        viewport: tuple[int, int] = (VIEWPORT["width"], VIEWPORT["height"]),
    ) -> None:
        self.executable = executable or find_chromium()
        if self.executable is None:
            raise FileNotFoundError("no Chromium found (apt-get install chromium)")
        self.probe = probe
        self.viewport = {"width": int(viewport[0]), "height": int(viewport[1])}
        self._playwright: Any | None = None
        self._context: Any | None = None
        self._profile: tempfile.TemporaryDirectory[str] | None = None
        self.page: Any | None = None
        self.frame_times: list[float] = []

    def __enter__(self) -> HeadlessBrowser:
        from playwright.sync_api import sync_playwright

        self._profile = tempfile.TemporaryDirectory(prefix="mj-chromium-")
        self._playwright = sync_playwright().start()
        context = self._playwright.chromium.launch_persistent_context(
            self._profile.name,
            executable_path=self.executable,
            args=list(CHROMIUM_ARGS),
            headless=True,
            viewport=self.viewport,
        )
        self._context = context
        page = context.pages[0] if context.pages else context.new_page()
        if self.probe:
            page.on("websocket", self._watch_socket)
        self.page = page
        return self

    def __exit__(self, *exc: object) -> None:
        if self._context is not None:
            self._context.close()
        if self._playwright is not None:
            self._playwright.stop()
        if self._profile is not None:
            self._profile.cleanup()
        self._context = self._playwright = self._profile = self.page = None

    def _watch_socket(self, socket: Any) -> None:
        socket.on("framereceived", lambda _frame: self.frame_times.append(time.perf_counter()))

    def frames_per_second(self, seconds: float) -> float:
        """Websocket frames per second the page receives over the next ``seconds``."""
        page = self._page()
        start = time.perf_counter()
        page.wait_for_timeout(seconds * 1000)  # lets Playwright deliver the frame events
        end = time.perf_counter()
        count = sum(1 for t in self.frame_times if start <= t <= end)
        return count / (end - start)

    def close_notice(self) -> bool:
        """Close the software-WebGL notice (shown without a GPU); True if it was there."""
        return bool(self._page().evaluate(CLOSE_NOTICE_SCRIPT))

    def _page(self) -> Any:
        if self.page is None:
            raise RuntimeError("the browser is not started (use it as a context manager)")
        return self.page

    def open(self, url: str, *, timeout: float = 60.0) -> None:
        """Load ``url`` and wait until the viewer's panel (its E-STOP button) is shown."""
        page = self._page()
        page.goto(url)
        self.button("E-STOP").wait_for(timeout=timeout * 1000)

    def warm_up(self, min_fps: float = 8.0, timeout: float = 90.0) -> float:
        """Wait until the page renders ``min_fps`` (software WebGL first compiles shaders
        and uploads meshes for several seconds); returns the last rate measured."""
        deadline = time.perf_counter() + timeout
        rate = self.render_rate(0.5)
        while rate < min_fps and time.perf_counter() < deadline:
            rate = self.render_rate(0.5)
        return rate

    def button(self, label: str) -> Any:
        """The Playwright locator of the button labelled exactly ``label``."""
        return self._page().get_by_role("button", name=label, exact=True)

    def click(self, label: str, *, timeout: float = 30.0) -> None:
        """Click the button labelled ``label`` with the mouse, as a person would.

        The mouse goes to the centre of the button's box and clicks without Playwright's
        wait for a stable layout and for navigations (several rendered frames, slow on
        software WebGL); a button outside the window is first scrolled into view.
        """
        locator = self.button(label)
        box = locator.bounding_box(timeout=timeout * 1000)
        if box is None or not self._inside(box):
            locator.scroll_into_view_if_needed(timeout=timeout * 1000)
            box = locator.bounding_box(timeout=timeout * 1000)
        if box is None or not self._inside(box):
            raise RuntimeError(f"button {label!r} cannot be brought into the window")
        self._page().mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)

    def _inside(self, box: dict[str, float]) -> bool:
        """Whether the centre of ``box`` lies in the window."""
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        return 0 <= x < self.viewport["width"] and 0 <= y < self.viewport["height"]

    def screenshot(self, path: str | Path | None = None, *, timeout: float = 120.0) -> np.ndarray:
        """Screenshot of the page as an (H, W, 3) array (also written to ``path``).

        It waits for the next rendered frame, which software WebGL may take seconds to draw.
        """
        png = self._page().screenshot(
            path=None if path is None else str(path), timeout=timeout * 1000
        )
        return png_to_array(png)

    def render_rate(self, seconds: float = 2.0) -> float:
        """Frames per second the page renders (requestAnimationFrame callbacks)."""
        return float(self._page().evaluate(RAF_RATE_SCRIPT, seconds * 1000.0))

    def text(self) -> str:
        """The page's visible text."""
        return str(self._page().inner_text("body"))
