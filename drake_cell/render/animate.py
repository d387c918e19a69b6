"""The optimal motions in Meshcat, exported as one self-contained HTML page that plays on a loop.

From one optimum (the ``drake-cell optimize --json`` object) or several side by
side, :func:`build_scene` makes one MultibodyPlant holding the cell's URDF once
per optimum, each copy welded to the world at its own offset along world Y. The
via-points (spheres), the end-effector's path (a thin tube) and a label are
registered as visual geometry on the copy's own bodies before Finalize: the
via-points and the path on the table body, in the table frame T, so that they
ride with the table; the label on the copy's mount, fixed in the world.
:func:`record` then publishes the diagram once per frame of trajectory time into
a Meshcat recording, and :func:`export_animation` writes Meshcat's static HTML
(the viewer's JavaScript and every command inlined) with ``write_atomic``.

The Meshcat server that the export needs internally listens on a free localhost
port chosen by the OS and is shut down when the export returns, in the thread
that started it (Drake aborts otherwise), so exports can run concurrently, in
threads or processes; no browser and no display are involved.

"""

from __future__ import annotations

import dataclasses as dc
import gc
import io
import json
import math
import time
import traceback
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    InMemoryMesh,
    Mesh,
    Meshcat,
    MeshcatAnimation,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody
from pydrake.systems.framework import Diagram, DiagramBuilder

from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.solution import Solution
from drake_cell.output import write_atomic
from drake_cell.pipeline.evaluation import Evaluation, evaluate, profiles

CELL_SPACING_M = 1.6  # the copies stand this far apart along world Y
HOLD_S = 0.5  # the scene rests this long after the longest cycle, before the loop restarts
PATH_SAMPLES_PER_S = 100  # resolution of the end-effector's path tube
VIA_RADIUS_M = 0.02
PATH_RADIUS_M = 0.005
VIA_RGBA = np.array([0.9, 0.1, 0.65, 1.0])  # magenta: via-points
PATH_RGBA = np.array([0.45, 0.15, 0.8, 1.0])  # purple: end-effector's path
LOOP_REPETITIONS = 1_000_000  # three.js plays a LoopRepeat clip this many times: "forever"
MOUNT = "mount"  # the link added to each copy of the URDF, in place of the world
DRAKE_NS = "http://drake.mit.edu"
FLOOR_Z_M = -0.1  # Meshcat's grid, moved from z = 0 (the workpiece's top) to just below the rail


@dc.dataclass(frozen=True)
class View:
    """Where the camera and the labels stand. M is a copy's mount frame (the world for the first copy)."""

    p_MTarget: tuple = (0.3, 0.2, 0.35)  # the camera aims at this point of the middle of the row of copies
    p_TargetCamera: tuple = (1.45, -1.4, 0.95)  # the camera's offset from its target: front right, above
    p_MLabel: tuple = (0.3, 0.2, 1.3)  # a label's centre, above its copy

    @property
    def label_yaw(self) -> float:
        """The rotation about z that turns a label's face (-y) toward the camera."""
        d = self.p_TargetCamera
        return float(np.arctan2(d[0], -d[1]))


VIEW = View()


@dc.dataclass(frozen=True)
class SampledMotion:
    """One optimum's motion at the animation's frame times, and what is drawn with it.

    ``q`` (K, nj) robot joints and ``q4`` (K,) the table, at the frame times (held at
    the end of the cycle); ``p_TV`` (N, 3) the via-points and ``p_TE`` (M, 3) the
    end-effector's path over one cycle, both in the table frame T.
    """

    label: str
    cycle_time_s: float
    q: np.ndarray
    q4: np.ndarray
    p_TV: np.ndarray
    p_TE: np.ndarray
    urdf_path: Path
    joint_names: tuple[str, ...]  # the robot's joints, in the order of q's columns
    table_joint: str  # the rail's joint (q4)
    table_link: str  # the body it moves: the via-points and the path ride on it
    X_LT: RigidTransform  # the workpiece frame T in that body's frame L


@dc.dataclass(frozen=True)
class Scene:
    """The diagram (plant + scene graph + Meshcat visualizer) and each copy's model instance."""

    diagram: Diagram
    plant: MultibodyPlant
    instances: list[ModelInstanceIndex]


@dc.dataclass(frozen=True)
class Recording:
    """What :func:`record` put into the Meshcat animation."""

    frames_per_second: float
    num_frames: int
    duration_s: float  # trajectory time covered: (num_frames - 1) / frames_per_second


# ---- the optimum -----------------------------------------------------------------------
MAX_FRAMES = 20_000  # frames of one page: at 30 fps about 11 minutes of cycle (each frame is a scene update)
MAX_FPS = 240.0  # frames per second of trajectory time: beyond any display's refresh rate
# An optimum JSON's size: the free form's with 60 control points a joint is 14 kB (the paper cell, T = 3 s); a
# file a thousand times larger is no optimum this tool wrote, and is refused before it is read.
MAX_OPTIMUM_BYTES = 16_000_000
MAX_LABEL_CHARS = 200  # a label is drawn as a texture above its cell: a few words (100,000 characters took 101 s)
MAX_CYCLE_S = 600.0  # a page shows at most 10 minutes of cycle (its path alone is 100 points a second)


def check_frame_rate(fps: float) -> float:
    """``fps`` if it is a frame rate in (0, MAX_FPS]; DrakeCellError otherwise."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise DrakeCellError(f"animate: expected a frame rate in (0, {MAX_FPS:g}] frames per second, got {fps}")
    return fps


def load_optimum(path: str | Path) -> tuple[Cell, Evaluation]:
    """The cell and the evaluated motion of an optimum JSON (``drake-cell optimize --json``); DrakeCellError
    unless it is a well-formed optimal solution whose preset can be rebuilt, whose motion is the one its timing
    gives on that cell (re-evaluated here: an edited file cannot show one motion under another's numbers), and
    that motion within every limit of the drives and joints: nothing beyond them goes to a controller."""
    path = Path(path)
    try:
        if path.is_file() and path.stat().st_size > MAX_OPTIMUM_BYTES:
            raise DrakeCellError(
                f"{path}: {path.stat().st_size / 1e6:.3g} MB, expected an optimum JSON of at most "
                f"{MAX_OPTIMUM_BYTES / 1e6:g} MB"
            )
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise DrakeCellError(f"{path}: no such optimum file") from None
    except RecursionError:
        raise DrakeCellError(f"{path}: not a valid optimum JSON (nested too deeply)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DrakeCellError(f"{path}: not a valid optimum JSON ({str(e).splitlines()[0]})") from None
    solution = Solution.from_json(data)
    if not solution.success or solution.evaluation is None:
        raise DrakeCellError(f"{path}: expected an optimal solution, got status '{solution.status.value}'")
    if not isinstance(solution.preset, dict):
        raise DrakeCellError(f"{path}: expected the cell's preset in 'preset', got {solution.preset!r}")
    cell = Cell.from_dict(solution.preset, path.parent)
    stored = solution.evaluation
    evaluation = evaluate(cell, solution.case, solution.timing, stored.bspline, stored.branch)
    if stored.timing != evaluation.timing or not math.isclose(
        stored.energy_total_J, evaluation.energy_total_J, rel_tol=1e-9
    ):
        raise DrakeCellError(
            f"{path}: its evaluation ({stored.energy_total_J:.6g} J, T = {stored.cycle_time_s:g} s) is not that of its "
            f"timing on its preset ({evaluation.energy_total_J:.6g} J, T = {evaluation.cycle_time_s:g} s)"
        )
    excess, limit = evaluation.limit_excess()
    if excess > FEASIBILITY_TOLERANCE:
        raise DrakeCellError(f"{path}: its motion exceeds a limit ({limit}): not an optimum to export")
    outside = evaluation.outside_position_limits
    if solution.case.position_limits and np.any(outside > 0):
        j = int(np.argmax(outside))
        raise DrakeCellError(
            f"{path}: its motion takes {evaluation.joint_names[j]} {outside[j]:.3g} beyond the URDF's position "
            "limits, which its case keeps: not an optimum to export"
        )
    return cell, evaluation


def default_label(evaluation: Evaluation) -> str:
    """The label "redundant cell" or "robot alone", with the energy and the cycle time."""
    text = "robot alone" if evaluation.case.robot_only else "redundant cell"
    return f"{text}  {evaluation.energy_total_J:.1f} J  T={evaluation.cycle_time_s:.2f} s"


def sample_motion(cell: Cell, evaluation: Evaluation, frame_times: np.ndarray, label: str) -> SampledMotion:
    """The motion at the frame times (held at the cycle's end), via-points and path in the table frame."""
    T = evaluation.cycle_time_s
    model = CaseModel.build(cell, evaluation.case, branch=evaluation.branch)
    frames = profiles(model, evaluation, np.clip(frame_times, 0.0, T))
    dense = profiles(model, evaluation, np.linspace(0.0, T, max(2, math.ceil(T * PATH_SAMPLES_PER_S) + 1)))
    p_TE = cell.in_workpiece_frame(cell.tool_positions(dense["q"]), dense["q4"])
    return SampledMotion(
        label=label,
        cycle_time_s=T,
        q=frames["q"],
        q4=frames["q4"],
        p_TV=cell.in_workpiece_frame(model.plan.p_WV0, np.zeros(model.num_via)),
        p_TE=p_TE,
        urdf_path=Path(cell.config.urdf_path),
        joint_names=cell.joint_names,
        table_joint=cell.table_joint.name(),
        table_link=cell.table_joint.child_body().name(),
        X_LT=cell.X_LT,
    )


def frame_times(cycle_times: Sequence[float], fps: float) -> np.ndarray:
    """k / fps for every frame of the longest cycle plus the hold at its end."""
    n = math.ceil((max(cycle_times) + HOLD_S) * fps) + 1
    return np.arange(n) / fps


def motions_of(
    optima: Sequence[tuple[Cell, Evaluation]], labels: Sequence[str] | None, fps: float
) -> list[SampledMotion]:
    """Every optimum's motion on one common set of frame times; checked before anything is allocated."""
    if not optima:
        raise DrakeCellError("animate: expected at least one optimum")
    if labels is not None and len(labels) != len(optima):
        raise DrakeCellError(f"animate: {len(labels)} labels for {len(optima)} optima")
    long = [label for label in labels or () if len(label) > MAX_LABEL_CHARS]
    if long:
        raise DrakeCellError(f"animate: a label of {len(long[0])} characters, expected at most {MAX_LABEL_CHARS}")
    check_frame_rate(fps)
    longest = max(e.cycle_time_s for _, e in optima)
    if longest > MAX_CYCLE_S:
        raise DrakeCellError(f"animate: a cycle of {longest:g} s, expected at most {MAX_CYCLE_S:g} s")
    if (longest + HOLD_S) * fps > MAX_FRAMES:
        raise DrakeCellError(
            f"animate: {longest:g} s at {fps:g} frames per second is {(longest + HOLD_S) * fps:.3g} frames, "
            f"expected at most {MAX_FRAMES} (a lower --fps)"
        )
    t = frame_times([e.cycle_time_s for _, e in optima], fps)
    names = labels if labels is not None else [default_label(e) for _, e in optima]
    return [sample_motion(c, e, t, name) for (c, e), name in zip(optima, names, strict=True)]


# ---- geometry ---------------------------------------------------------------------------
def mounted_urdf(urdf_path: Path) -> str:
    """The URDF with every joint to the world re-parented to a new link ``mount``.

    A copy can then be welded anywhere: X_WM places its world-fixed parts (the
    column, the rail) and the table's rail joint together.
    """
    ET.register_namespace("drake", DRAKE_NS)
    root = ET.parse(urdf_path).getroot()
    ET.SubElement(root, "link", name=MOUNT)
    for parent in root.iter("parent"):
        if parent.get("link") == "world":
            parent.set("link", MOUNT)
    return ET.tostring(root, encoding="unicode")


def tube_obj(p: np.ndarray, radius: float, sides: int = 8) -> str:
    """An OBJ mesh of a tube of the given radius along the polyline p (M, 3), open at both ends.

    The rings follow the path by parallel transport, so the tube does not twist.
    """
    p = np.asarray(p, dtype=float)
    p = p[np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-6]]  # drop repeated points
    if len(p) < 2:  # a path that stands still: a short vertical stub, so the mesh is valid
        p = np.array([p[0], p[0] + [0.0, 0.0, 1e-3]])
    u, w = _ring_frames(p)
    phi = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(phi)[None, :, None] * u[:, None, :] + np.sin(phi)[None, :, None] * w[:, None, :]
    vertices = (p[:, None, :] + radius * ring).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(len(p) - 1), np.arange(sides), indexing="ij")
    a, b = i * sides + j, i * sides + (j + 1) % sides
    c, d = a + sides, b + sides
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3) + 1
    lines = [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in vertices]
    lines += [f"f {x} {y} {z}" for x, y, z in faces]
    return "\n".join(lines) + "\n"


def _ring_frames(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors u, w (M, 3) normal to the polyline at each vertex, carried along by parallel transport."""
    seg = np.diff(p, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    tangent = np.vstack([seg[:1], seg[:-1] + seg[1:], seg[-1:]])
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    incoming = np.vstack([seg[:1], seg])
    tangent = np.where(norm > 1e-9, tangent / np.maximum(norm, 1e-12), incoming)  # a reversal: incoming
    u = np.zeros_like(p)
    u_prev = np.cross(tangent[0], [0.0, 0.0, 1.0] if abs(tangent[0, 2]) < 0.9 else [1.0, 0.0, 0.0])
    for k, t in enumerate(tangent):  # not a hot path: a few hundred vertices, once per export
        v = u_prev - (u_prev @ t) * t
        if np.linalg.norm(v) < 1e-9:
            v = np.cross(t, [0.0, 0.0, 1.0] if abs(t[2]) < 0.9 else [1.0, 0.0, 0.0])
        u[k] = u_prev = v / np.linalg.norm(v)
    return u, np.cross(tangent, u)


def label_mesh(text: str, height_m: float = 0.12) -> Mesh:
    """A flat, textured rectangle in its x-z plane (facing -y) showing ``text``, centred on its origin."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    px_per_m, dpi = 1200, 100
    size_pt = 0.55 * height_m * px_per_m * 72 / dpi
    fig = Figure(figsize=(1.0, height_m * px_per_m / dpi), dpi=dpi, facecolor=(0.15, 0.15, 0.18))
    canvas = FigureCanvasAgg(fig)
    label = fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=size_pt, color="white")
    text_px = label.get_window_extent(canvas.get_renderer()).width
    width_m = (text_px + 0.6 * height_m * px_per_m) / px_per_m
    fig.set_figwidth(width_m * px_per_m / dpi)
    png = io.BytesIO()
    canvas.print_png(png)
    w, h = width_m / 2, height_m / 2
    obj = (
        "mtllib label.mtl\n"
        f"v {-w} 0 {-h}\nv {w} 0 {-h}\nv {w} 0 {h}\nv {-w} 0 {h}\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 -1 0\n"
        "usemtl label\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
    )
    mtl = "newmtl label\nKa 1 1 1\nKd 1 1 1\nmap_Kd label.png\n"
    mesh = InMemoryMesh()
    mesh.mesh_file = MemoryFile(obj, ".obj", "label.obj")
    mesh.supporting_files = {
        "label.mtl": MemoryFile(mtl, ".mtl", "label.mtl"),
        # pydrake's stub: a str; its contents are bytes (a std::string), as contents() gives
        "label.png": MemoryFile(png.getvalue(), ".png", "label.png"),  # pyright: ignore[reportArgumentType]
    }
    return Mesh(mesh)


def add_cell(plant: MultibodyPlant, motion: SampledMotion, index: int) -> ModelInstanceIndex:
    """Adds one copy of the cell at index * CELL_SPACING_M along world Y, with its via-points, path, label."""
    parser = Parser(plant, f"cell{index}")
    (instance,) = parser.AddModelsFromString(mounted_urdf(motion.urdf_path), "urdf")
    # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
    X_WM = RigidTransform([0.0, index * CELL_SPACING_M, 0.0])  # pyright: ignore[reportCallIssue, reportArgumentType]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(MOUNT, instance), X_WM)
    table: RigidBody = plant.GetBodyByName(motion.table_link, instance)
    X_LT = motion.X_LT
    for k, p_TV in enumerate(motion.p_TV):
        X_LV = X_LT @ RigidTransform(p_TV)
        plant.RegisterVisualGeometry(table, X_LV, Sphere(VIA_RADIUS_M), f"via_point_{k + 1}", VIA_RGBA)  # pyright: ignore[reportArgumentType]
    path = InMemoryMesh()
    path.mesh_file = MemoryFile(tube_obj(motion.p_TE, PATH_RADIUS_M), ".obj", "ee_path.obj")
    plant.RegisterVisualGeometry(table, X_LT, Mesh(path), "ee_path", PATH_RGBA)  # pyright: ignore[reportArgumentType]
    mount = plant.GetBodyByName(MOUNT, instance)
    X_MLabel = RigidTransform(RotationMatrix.MakeZRotation(VIEW.label_yaw), VIEW.p_MLabel)  # pyright: ignore[reportCallIssue, reportArgumentType]
    plant.RegisterVisualGeometry(mount, X_MLabel, label_mesh(motion.label), "label", np.ones(4))  # pyright: ignore[reportArgumentType]
    return instance


def build_scene(motions: Sequence[SampledMotion], meshcat: Meshcat | None) -> Scene:
    """One plant with a copy of the cell per motion, visualised in ``meshcat`` (if given)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    instances = [add_cell(plant, m, i) for i, m in enumerate(motions)]
    plant.Finalize()
    if meshcat is not None:
        params = MeshcatVisualizerParams()
        params.delete_on_initialization_event = False
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    return Scene(builder.Build(), plant, instances)


def scene_positions(scene: Scene, motions: Sequence[SampledMotion]) -> np.ndarray:
    """The plant's positions (K, nq) at every frame: each copy's robot joints from q, its rail from q4."""
    plant = scene.plant
    q = np.zeros((len(motions[0].q4), plant.num_positions()))
    for instance, m in zip(scene.instances, motions, strict=True):
        robot = [plant.GetJointByName(j, instance).position_start() for j in m.joint_names]
        q[:, robot] = m.q
        q[:, plant.GetJointByName(m.table_joint, instance).position_start()] = m.q4
    return q


# ---- recording and export ---------------------------------------------------------------
def record(scene: Scene, motions: Sequence[SampledMotion], meshcat: Meshcat, fps: float) -> Recording:
    """Publishes every frame into a looping Meshcat recording at ``fps`` frames per second."""
    q = scene_positions(scene, motions)
    context = scene.diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    scene.plant.SetPositions(plant_context, q[0])
    scene.diagram.ForcedPublish(context)  # sends the objects (not part of an animation)
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    for k, q_k in enumerate(q):
        # Mid-frame time: the recording files it under frame floor(t * fps) = k, free of round-off.
        context.SetTime((k + 0.5) / fps)
        scene.plant.SetPositions(plant_context, q_k)
        scene.diagram.ForcedPublish(context)
    meshcat.StopRecording()
    animation = meshcat.get_mutable_recording()
    animation.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
    animation.set_repetitions(LOOP_REPETITIONS)
    animation.set_autoplay(True)
    meshcat.PublishRecording()
    return Recording(fps, len(q), (len(q) - 1) / fps)


def new_meshcat() -> Meshcat:
    """A Meshcat server on a free localhost port (the OS picks it), without the stats panel."""
    return Meshcat(MeshcatParams(host="localhost", port=0, show_stats_plot=False))


def set_view(meshcat: Meshcat, num_cells: int) -> None:
    """Aims the camera at the middle of the row of copies; lowers the grid below the cells, hides the axes."""
    p_WTarget = np.add(VIEW.p_MTarget, [0.0, (num_cells - 1) * CELL_SPACING_M / 2, 0.0])
    # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
    meshcat.SetCameraPose(p_WTarget + VIEW.p_TargetCamera, p_WTarget)  # pyright: ignore[reportArgumentType]
    meshcat.SetTransform("/Grid", RigidTransform([0.0, 0.0, FLOOR_Z_M]))  # pyright: ignore[reportCallIssue, reportArgumentType]
    meshcat.SetProperty("/Axes", "visible", False)  # its red x axis would pass for the robot's orange


def render_html(motions: Sequence[SampledMotion], fps: float = 30.0) -> tuple[str, Recording]:
    """The static HTML of the recorded scene, and what was recorded; the server is shut down after."""
    meshcat = new_meshcat()
    diagrams: list[weakref.ref] = []
    try:
        html, recording = _recorded_page(motions, meshcat, fps, diagrams)
    except BaseException as e:
        traceback.clear_frames(e.__traceback__)  # the failed call's locals must not keep the diagram
        raise
    finally:
        # Drake destroys a Meshcat only in the thread that made it (elsewhere it aborts the process).
        # The diagram shares it through its visualizer and is a reference cycle, which the garbage
        # collector may free in any thread: wait until it is gone, so that ``del`` drops the last
        # reference and the server stops now, in this thread.
        _wait_until_collected(diagrams)
        del meshcat
    return html, recording


def _recorded_page(
    motions: Sequence[SampledMotion], meshcat: Meshcat, fps: float, diagrams: list[weakref.ref]
) -> tuple[str, Recording]:
    """Builds the scene, records it and returns the static HTML; the diagram stays local to this call."""
    scene = build_scene(motions, meshcat)
    diagrams.append(weakref.ref(scene.diagram))
    set_view(meshcat, len(motions))
    recording = record(scene, motions, meshcat, fps)
    return meshcat.StaticHtml(), recording


def _wait_until_collected(refs: list[weakref.ref], timeout_s: float = 30.0) -> None:
    """Collects garbage until every referent is gone (another thread may be collecting meanwhile)."""
    deadline = time.monotonic() + timeout_s
    while any(r() is not None for r in refs):
        if not gc.collect():  # 0 also when another thread's collection is under way: let it finish
            time.sleep(0.005)
        if time.monotonic() > deadline:
            raise RuntimeError("the animation's diagram was not freed; its Meshcat server would outlive it")


def export_animation(
    optima: Sequence[tuple[Cell, Evaluation]], out_html: Path, labels: Sequence[str] | None = None, fps: float = 30.0
) -> Path:
    """Writes the motions (each a cell and its evaluated motion), side by side and on a loop, as one
    self-contained HTML page."""
    html, _ = render_html(motions_of(optima, labels, fps), fps)
    return write_atomic(out_html, html)
