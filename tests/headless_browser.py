"""Debian's Chromium, headless and offline, through Playwright: for the browser test and the animation benchmark.

Playwright's own browser download is not reachable here, so it launches the
``chromium`` on PATH (``apt-get install chromium``) with ``executable_path``. Every
request and WebSocket of the page's context whose URL is not ``file:`` is refused
and recorded in :attr:`OfflinePage.refused`.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import matplotlib.image
import numpy as np
from matplotlib.colors import rgb_to_hsv

if TYPE_CHECKING:
    from playwright.sync_api import Page, Playwright, Route, WebSocketRoute

CHROMIUM = shutil.which("chromium")
# Playwright adds --headless and its own defaults (no first run, sync, component update, extensions...).
FLAGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-background-networking"]


def missing() -> str | None:
    """Why no browser can be driven here (Chromium or Playwright not installed), or None."""
    if CHROMIUM is None:
        return "chromium not installed: apt-get install chromium"
    if importlib.util.find_spec("playwright") is None:
        return "playwright not installed: pip install playwright (in the dev extra)"
    return None


@dataclass
class OfflinePage:
    """A page of headless Chromium and the non-file URLs it asked for (each one refused)."""

    page: Page
    refused: list[str] = field(default_factory=list)

    def _allow_file_only(self, route: Route) -> None:
        if route.request.url.startswith("file:"):
            route.continue_()
        else:
            self.refused.append(route.request.url)
            route.abort()

    def _refuse_web_socket(self, ws: WebSocketRoute) -> None:
        self.refused.append(ws.url)
        ws.close()

    def screenshot(self) -> np.ndarray:
        """The page as an RGB image (height, width, 3), floats in [0, 1]."""
        return matplotlib.image.imread(io.BytesIO(self.page.screenshot()), format="png")[..., :3]


@contextlib.contextmanager
def offline_page(playwright: Playwright, width: int, height: int) -> Iterator[OfflinePage]:
    """Launches a fresh headless Chromium with one page of width x height CSS px (scale 1); closes it on exit."""
    browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
    try:
        context = browser.new_context(viewport={"width": width, "height": height}, device_scale_factor=1)
        offline = OfflinePage(context.new_page())
        context.route("**/*", offline._allow_file_only)
        context.route_web_socket("**/*", offline._refuse_web_socket)
        yield offline
    finally:
        browser.close()


def robot_pixels(rgb: np.ndarray) -> np.ndarray:
    """A mask of the pixels in the robot's orange (hue 15-45 degrees, saturated, lit) of an RGB image."""
    hsv = rgb_to_hsv(np.clip(rgb, 0.0, 1.0))
    return (hsv[..., 0] > 15 / 360) & (hsv[..., 0] < 45 / 360) & (hsv[..., 1] > 0.5) & (hsv[..., 2] > 0.4)
