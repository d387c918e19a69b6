"""The paper case's side-by-side animation: its size, and how soon headless Chromium draws its first frame.

The page is the robot alone and the redundant cell side by side (regenerative
drives, paper via timing), at the paper's optimal cycle times (Fig. 2: 3.23 s
and 2.25 s) with equal segments and t_a = T/3, recorded at 30 frames per second:
the page's size depends on the cycle times and the frame rate, not on the exact
segment times.

``html_first_frame_s`` is real wall time, cold: from launching a fresh headless
Chromium (swiftshader WebGL, no GPU, new profile) to the end of the first animation
frame in which the robot's meshes are in the scene and the viewer has rendered
them. The browser starts on about:blank and is sent to the page's ``file://`` URL
over the DevTools protocol as soon as it listens (``Page.navigate``). The frame is
marked from inside the page by a ``requestAnimationFrame`` hook installed before the
page's scripts run (``Page.addScriptToEvaluateOnNewDocument``) and converted to wall
time with ``performance.timeOrigin``; a screenshot then confirms that the robot's
orange is on screen. The median of 3 launches. (A second load in the same, warm
browser takes about half as long.) Without Chromium, ``html_first_frame_s`` is None.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from drake_cell import animate, chromium

PRESET = Path(__file__).resolve().parent.parent / "models" / "paper_literal.yaml"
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


def paper_optimum(robot_only: bool) -> dict:
    T = PAPER_OPTIMA[robot_only]
    return {
        "preset": str(PRESET),
        "case": {"robot_only": robot_only, "regenerative": True, "via_timing": "paper", "table_formula": "corrected"},
        "cycle_time_s": T,
        "segment_times_s": [T / 5] * 5,
        "accel_time_s": None if robot_only else T / 3,
        "status": "paper optimal cycle time, equal segments",
    }


def first_frame_s(browser: chromium.HeadlessChromium, url: str, t0: float, timeout_s: float = 30.0) -> float:
    """Wall time from t0 (epoch s) to the first frame that drew the robot, navigating to url now."""
    browser.call("Page.addScriptToEvaluateOnNewDocument", source=FIRST_FRAME_HOOK)
    since = len(browser.events)
    browser.call("Page.navigate", url=url)
    browser.wait_for_event("Page.loadEventFired", since, timeout_s)
    deadline = time.monotonic() + timeout_s
    while (drawn_ms := browser.evaluate("window.__firstFrameMs")) is None:
        if time.monotonic() > deadline:
            raise TimeoutError("the page drew no frame with the robot")
        time.sleep(0.01)
    origin_ms = browser.evaluate("performance.timeOrigin")
    if not chromium.robot_pixels(browser.screenshot()).sum() > 100:
        raise RuntimeError("the page's first frame was marked, but the robot is not on screen")
    return (origin_ms + drawn_ms) / 1e3 - t0


def run() -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_html_") as tmp:
        page = Path(tmp) / "animation.html"
        animate.export_animation([paper_optimum(True), paper_optimum(False)], page, ["robot alone", "redundant cell"])
        figures = {"html_bytes": page.stat().st_size, "html_first_frame_s": None}
        if chromium.find_chromium() is None:
            print("chromium not installed (apt-get install chromium): html_first_frame_s not measured")
            return figures
        figures["html_first_frame_s"] = statistics.median(cold_first_frame_s(page) for _ in range(LAUNCHES))
        return figures


def cold_first_frame_s(page: Path) -> float:
    """Wall time from launching a fresh headless Chromium to its first frame of the page with the robot."""
    t0 = time.time()
    with chromium.HeadlessChromium(960, 640) as browser:
        return first_frame_s(browser, page.as_uri(), t0)


if __name__ == "__main__":
    print(run())
