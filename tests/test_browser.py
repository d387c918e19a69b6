"""The exported page in a real browser: headless Chromium shows the robots, animates them, loops, fetches nothing.

Debian's Chromium is driven by Playwright (tests/headless_browser.py) and may load
file URLs only: every other request is refused through routing, and recorded.
Where the robots stand on screen comes from the page itself: the bounding boxes
of their orange links, projected with the viewer's camera. The pixels there must
be the robot's orange, and they must change as the animation plays. The
screenshots are kept in the test's tmp_path for a look.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import headless_browser
import matplotlib.image
import numpy as np
import pytest

from drake_cell.case import Case
from drake_cell.cell.plant import Cell
from drake_cell.pipeline.evaluation import evaluate
from drake_cell.render import animate
from drake_cell.timing import Timing

REPO = Path(__file__).resolve().parents[1]
PRESET = REPO / "models" / "paper_literal.yaml"
CELLS = ("cell0", "cell1")
ORANGE_LINKS = ("link1", "link2")  # the robot's orange links (URDF material robot_orange)
WIDTH, HEIGHT = 800, 500
CYCLE_TIME_S = 3.0

if reason := headless_browser.missing():
    pytest.skip(reason, allow_module_level=True)


@pytest.fixture(scope="module")
def html(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The page under test: the robot alone and the redundant cell side by side, on hand-picked timings."""
    cell = Cell.from_yaml(PRESET)
    optima = [
        (
            cell,
            evaluate(
                cell,
                Case(robot_only=alone, via_timing="paper"),
                Timing((CYCLE_TIME_S / 5,) * 5, None if alone else 1.0),
            ),
        )
        for alone in (True, False)
    ]
    out = tmp_path_factory.mktemp("browser") / "side.html"
    return animate.export_animation(optima, out, labels=["robot alone", "redundant cell"])


# The screen rectangle [x0, y0, x1, y1] (CSS px) of each cell's orange links, from the viewer's camera.
ROBOT_BOXES_JS = """(() => {
  const THREE = MeshCat.THREE;
  const rect = viewer.renderer.domElement.getBoundingClientRect();
  return CELLS.map(cell => {
    const box = new THREE.Box3();
    for (const link of LINKS) {
      const node = viewer.scene_tree.find(["drake", "visualizer", cell, "scara_cell", link]);
      node.object.updateMatrixWorld(true);
      box.expandByObject(node.object);
    }
    const xs = [], ys = [];
    for (const x of [box.min.x, box.max.x]) for (const y of [box.min.y, box.max.y])
      for (const z of [box.min.z, box.max.z]) {
        const v = new THREE.Vector3(x, y, z).project(viewer.camera);
        xs.push(rect.left + (v.x + 1) / 2 * rect.width);
        ys.push(rect.top + (1 - v.y) / 2 * rect.height);
      }
    return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
  });
})()""".replace("CELLS", json.dumps(CELLS)).replace("LINKS", json.dumps(ORANGE_LINKS))

# True once the robots' meshes are in the scene and a frame has been rendered since they arrived.
DRAWN_JS = """(() => {
  if (typeof viewer === "undefined") return false;
  let meshes = 0;
  viewer.scene_tree.find(["drake", "visualizer", "cell0", "scara_cell", "link1"]).object
    .traverse(o => { meshes += o.isMesh ? 1 : 0; });
  return meshes > 0 && !viewer.needs_render && viewer.animator.actions.length > 0;
})()"""


@pytest.fixture(scope="module")
def browser(html: Path) -> Iterator[headless_browser.OfflinePage]:
    """The page open in headless Chromium, once the robots are drawn."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright, headless_browser.offline_page(playwright, WIDTH, HEIGHT) as b:
        b.page.goto(html.as_uri())
        b.page.wait_for_function(DRAWN_JS, polling=50, timeout=30_000)
        yield b


def animation_time(browser: headless_browser.OfflinePage) -> float:
    return browser.page.evaluate("viewer.animator.actions[0].time")


def region_mask(boxes: list[list[float]], margin: int = 3) -> np.ndarray:
    """A mask of the union of the screen rectangles (widened by margin pixels)."""
    mask = np.zeros((HEIGHT, WIDTH), dtype=bool)
    for x0, y0, x1, y1 in boxes:
        r0, r1 = max(int(y0) - margin, 0), min(int(np.ceil(y1)) + margin, HEIGHT)
        c0, c1 = max(int(x0) - margin, 0), min(int(np.ceil(x1)) + margin, WIDTH)
        mask[r0:r1, c0:c1] = True
    return mask


def frozen_view(browser: headless_browser.OfflinePage) -> tuple[np.ndarray, list[list[float]], float]:
    """Pauses the animation: a screenshot, the robots' screen boxes and the animation time, all of one pose."""
    browser.page.evaluate("viewer.animator.pause()")
    image = browser.screenshot()
    return image, browser.page.evaluate(ROBOT_BOXES_JS), animation_time(browser)


def test_page_shows_the_robots_and_animates_them(browser: headless_browser.OfflinePage, tmp_path: Path) -> None:
    # The animation plays by itself.
    t0 = animation_time(browser)
    time.sleep(0.3)
    assert animation_time(browser) > t0
    # The first view at 1.0 s, when the pick lift (the quill alone) ends and the links start to turn
    # toward the place; then the animation plays on for 0.8 s of wall time.
    browser.page.evaluate("viewer.animator.pause(); viewer.animator.seek(1.0)")
    first, boxes1, t1 = frozen_view(browser)
    browser.page.evaluate("viewer.animator.play()")
    time.sleep(0.8)
    second, boxes2, t2 = frozen_view(browser)
    browser.page.evaluate("viewer.animator.play()")
    matplotlib.image.imsave(tmp_path / "first.png", first)
    matplotlib.image.imsave(tmp_path / "second.png", second)

    # (a) Not a blank canvas; the robot's orange is where each robot stands, and only there.
    assert first.std(axis=(0, 1)).max() > 0.05
    orange = headless_browser.robot_pixels(first)
    for box in boxes1:
        inside = orange & region_mask([box])
        assert inside.sum() >= 150, f"too few orange pixels where a robot stands {box}: {inside.sum()}"
    assert (orange & region_mask(boxes1)).sum() >= 0.97 * orange.sum()

    # (b) The animation advanced (without wrapping round) and the robots' region changed.
    assert t1 == pytest.approx(1.0, abs=1e-6)
    assert 1.3 < t2 < CYCLE_TIME_S + animate.HOLD_S, f"the animation went from {t1} s to {t2} s in 0.8 s"
    region = region_mask(boxes1 + boxes2)
    changed = np.abs(second - first).max(axis=-1) > 0.1
    assert changed[region].mean() > 0.05, f"only {changed[region].mean():.1%} of the robots' region changed"


def test_animation_loops(browser: headless_browser.OfflinePage) -> None:
    duration = browser.page.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(CYCLE_TIME_S + animate.HOLD_S, abs=0.05)
    browser.page.evaluate(f"viewer.animator.seek({duration - 0.1})")
    time.sleep(0.4)
    assert animation_time(browser) < duration - 0.1, "the clip did not start over"


def test_page_made_no_network_request(browser: headless_browser.OfflinePage) -> None:
    assert not browser.refused, f"the page asked for non-file URLs: {browser.refused}"
    # The routing does catch what a page asks for: a fetch and a WebSocket of its own are refused and recorded.
    fetched = browser.page.evaluate("fetch('http://127.0.0.1:9/probe').then(() => 'loaded', () => 'refused')")
    closed = browser.page.evaluate("""new Promise(done => {
      const ws = new WebSocket('ws://127.0.0.1:9/probe'); ws.onclose = () => done('refused'); })""")
    assert (fetched, closed) == ("refused", "refused")
    assert browser.refused == ["http://127.0.0.1:9/probe", "ws://127.0.0.1:9/probe"]
