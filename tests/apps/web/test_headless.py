"""Helpers of the headless-browser driver that need no browser: projection, pixel counts."""

import numpy as np

from mj_manipulator.apps.web.headless import (
    CHROMIUM_ARGS,
    distinct_colours,
    find_chromium,
    magenta_pixels,
    project,
)


class Camera:
    """A camera at the origin looking down +x (OpenCV axes: z forward, y down)."""

    position = np.zeros(3)
    # Rotation whose columns are the camera axes in the world: x -> -y, y -> -z, z -> +x.
    wxyz = np.array([0.5, -0.5, 0.5, -0.5])
    fov = np.pi / 2
    image_width, image_height = 800, 600


def test_projection_follows_the_opencv_camera():
    assert np.allclose(project(Camera, [2.0, 0.0, 0.0]), [400, 300])
    # 1 m to the left at 2 m depth with a 90 degree vertical fov: 150 px left of centre.
    assert np.allclose(project(Camera, [2.0, 1.0, 0.0]), [250, 300])
    assert np.allclose(project(Camera, [2.0, 0.0, 1.0]), [400, 150])  # up is up the image


def test_pixel_counts():
    image = np.zeros((10, 10, 3), dtype=np.uint8)
    assert distinct_colours(image) == 1
    image[:2, :3] = (200, 30, 210)  # shaded magenta
    image[5, 5] = (255, 255, 255)
    assert magenta_pixels(image) == 6 and distinct_colours(image) == 3


def test_chromium_is_headless_without_gpu_or_network_chatter():
    assert "--headless=new" in CHROMIUM_ARGS and "--use-angle=swiftshader" in CHROMIUM_ARGS
    path = find_chromium()
    assert path is None or path.endswith(("chromium", "chromium-browser", "google-chrome"))
