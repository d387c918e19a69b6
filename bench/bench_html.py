"""The paper case's side-by-side animation: its size, and how soon headless Chromium draws its first frame.

The page is the robot alone and the redundant cell side by side (regenerative
drives, paper via timing), at the paper's optimal cycle times (Fig. 2: 3.23 s
and 2.25 s) with equal segments and t_a = T/3, recorded at 30 frames per second:
the page's size depends on the cycle times and the frame rate, not on the exact
segment times.

``html_first_frame_s`` is real wall time, cold: from launching a fresh headless
Chromium (Debian's, through Playwright's ``executable_path``; swiftshader WebGL, no
GPU, new profile) to the end of the first animation frame in which the robot's
meshes are in the scene and the viewer has rendered them. Playwright's driver is
started once beforehand, outside the timing. As soon as the browser is up, a new
page is sent to the page's ``file://`` URL (``page.goto``; every other URL refused,
tests/headless_browser.py). The frame is marked from inside the page by a
``requestAnimationFrame`` hook installed before the page's scripts run
(``page.add_init_script``) and converted to wall time with
``performance.timeOrigin``; a screenshot then confirms that the robot's orange is
on screen. The median of 3 launches. (A second load in the same, warm browser
takes about half as long.) Without Chromium or Playwright, ``html_first_frame_s``
is None.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

import headless_browser  # noqa: E402  # pyright: ignore[reportMissingImports] (tests/, on sys.path above)

from drake_cell import Case, Cell, Evaluation, Timing, evaluate  # noqa: E402
from drake_cell.cell.presets import MODELS_DIR  # noqa: E402
from drake_cell.render import animate  # noqa: E402

if TYPE_CHECKING:
    from playwright.sync_api import Playwright

PRESET = MODELS_DIR / "paper_literal.yaml"
PAPER_OPTIMA = {True: 3.23, False: 2.25}  # robot_only -> the paper's optimal cycle time (s), Fig. 2
LAUNCHES = 3

# Marks the first frame drawn with the robot in it, in ms since navigation start.
FIRST_FRAME_HOOK = """(() => {
  const raf = window.requestAnimationFrame.bind(window);
  window.__firstFrameMs = null;
  const robotDrawn = () => {
    if (typeof viewer === "undefined" || viewer.needs_render) return false;
    let meshes = 0;
    viewer.scene_tree.find(["drake", "visualizer", "cell0", "scara_cell", "link1"]).object
      .traverse(o => { meshes += o.isMesh ? 1 : 0; });
    return meshes > 0;
  };
  window.requestAnimationFrame = cb => raf(ts => {
    cb(ts);
    if (window.__firstFrameMs === null && robotDrawn()) window.__firstFrameMs = performance.now();
  });
})();"""


def paper_motion(cell: Cell, robot_only: bool) -> tuple[Cell, Evaluation]:
    """The motion at the paper's optimal cycle time with equal segments and t_a = T/3."""
    T = PAPER_OPTIMA[robot_only]
    return cell, evaluate(cell, Case(robot_only=robot_only, via_timing="paper"), Timing((T / 5,) * 5))


def cold_first_frame_s(playwright: Playwright, url: str, timeout_ms: float = 30_000) -> float:
    """Wall time from launching a fresh headless Chromium to its first frame of url with the robot drawn."""
    t0 = time.time()
    with headless_browser.offline_page(playwright, 960, 640) as browser:
        browser.page.add_init_script(FIRST_FRAME_HOOK)
        browser.page.goto(url)
        browser.page.wait_for_function("window.__firstFrameMs !== null", polling=10, timeout=timeout_ms)
        drawn_ms = browser.page.evaluate("performance.timeOrigin + window.__firstFrameMs")
        if not headless_browser.robot_pixels(browser.screenshot()).sum() > 100:
            raise RuntimeError("the page's first frame was marked, but the robot is not on screen")
    return drawn_ms / 1e3 - t0


def run() -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_html_") as tmp:
        page = Path(tmp) / "animation.html"
        cell = Cell.from_yaml(PRESET)
        motions = [paper_motion(cell, True), paper_motion(cell, False)]
        animate.export_animation(motions, page, ["robot alone", "redundant cell"])
        figures = {"html_bytes": page.stat().st_size, "html_first_frame_s": None}
        if reason := headless_browser.missing():
            print(f"{reason}: html_first_frame_s not measured")
            return figures
        from playwright.sync_api import sync_playwright

        with sync_playwright() as playwright:
            launches = [cold_first_frame_s(playwright, page.as_uri()) for _ in range(LAUNCHES)]
        figures["html_first_frame_s"] = statistics.median(launches)
        return figures


if __name__ == "__main__":
    print(run())
