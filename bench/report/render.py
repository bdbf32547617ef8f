"""Pictures of the robot, rendered offscreen by MuJoCo from an MJCF scene.

MuJoCo picks its OpenGL backend once, when it is first imported, from ``MUJOCO_GL``; in
``cdrpm-bench all`` the engines have imported it long before the report is built. So the
pictures are drawn in a child process (``python -m bench.report.render``) started with
``MUJOCO_GL=osmesa`` (Mesa's software renderer, Debian's ``libosmesa6``: no GPU, no display),
falling back to ``egl`` (``libegl-mesa0``). A crash of the GL stack then costs a picture, not
the report.

Run ``python -m bench.report.render docs/robot.png`` to redraw the picture of the shipped
model that the README shows.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from cdrpm_ref import CdrpmError

#: The shipped model: the robot file and the scene that includes it.
MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "kntu_cdrpm"

#: OpenGL backends tried in turn when ``MUJOCO_GL`` is not set: software first.
BACKENDS = ("osmesa", "egl")

# A light sky behind the robot, so that the dark cables read on a page.
_SKY = (
    '  <asset><texture name="report_sky" type="skybox" builtin="gradient"'
    ' rgb1="1 1 1" rgb2="0.86 0.89 0.93" width="64" height="64"/></asset>\n'
)


class RenderError(CdrpmError):
    """MuJoCo could not draw (no OpenGL backend, or the child process failed)."""


@dataclass
class View:
    """One picture.

    Attributes:
        qpos: (7,) the platform's free-joint position: G in A [m], then the quaternion of B in
            A, ``[w, x, y, z]``.
        width: picture width [px].
        height: picture height [px].
        lookat: (3,) point the camera looks at, in A [m]; None frames the whole model.
        distance: camera distance from ``lookat`` [m]; None frames the whole model.
        azimuth: camera azimuth [deg] (MuJoCo's convention).
        elevation: camera elevation [deg], negative looks down.
        ghost: (7,) a second platform pose drawn as a translucent box (the centre of the
            motion), or None.
        trail: (K, 3) points in A [m] joined by a thin line (the desired path), or empty.
        ghost_half: (3,) half sizes of the ghost box [m].
    """

    qpos: list[float]
    width: int = 960
    height: int = 600
    lookat: list[float] | None = None
    distance: float | None = None
    azimuth: float = 135.0
    elevation: float = -20.0
    ghost: list[float] | None = None
    trail: list[list[float]] = field(default_factory=list)
    ghost_half: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])


def shipped_model() -> tuple[str, str, str]:
    """The shipped MJCF: (model name, robot file text, scene file text).

    Where the package is installed without the repository's ``models/``, the same files are
    generated from the preset (``tests/test_models.py`` keeps the two identical).
    """
    if not (MODEL_DIR / "scene.xml").exists():
        from bench import mjcf
        from cdrpm_ref import Robot

        robot = Robot.kntu_cdrpm()
        return "kntu_cdrpm", mjcf.robot_mjcf(robot), mjcf.scene_mjcf(robot)
    scene = (MODEL_DIR / "scene.xml").read_text()
    match = re.search(r'<include file="([^"]+)\.xml"/>', scene)
    name = match.group(1) if match else "kntu_cdrpm"
    return name, (MODEL_DIR / f"{name}.xml").read_text(), scene


def render(name: str, robot_xml: str, scene_xml: str, views: list[View]) -> list[bytes]:
    """Draw views of a scene; PNG bytes, one per view.

    Args:
        name: stem of the robot file that the scene includes (``<name>.xml``).
        robot_xml: the robot file's text.
        scene_xml: the scene file's text.
        views: the pictures to draw.

    Returns:
        One PNG (bytes) per view.

    Raises:
        RenderError: no backend could draw; the message names each backend's failure.
    """
    if not views:
        return []
    env_gl = os.environ.get("MUJOCO_GL")
    backends = (env_gl,) if env_gl else BACKENDS
    failures = []
    with tempfile.TemporaryDirectory(prefix="cdrpm-render-") as tmp:
        folder = Path(tmp)
        request = {
            "name": name,
            "robot_xml": robot_xml,
            "scene_xml": scene_xml,
            "views": [asdict(v) for v in views],
            "out": str(folder),
        }
        (folder / "request.json").write_text(json.dumps(request))
        for backend in backends:
            env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
            try:
                proc = subprocess.run(
                    [sys.executable, "-m", "bench.report.render", "--request", tmp],
                    capture_output=True,
                    text=True,
                    env=env,
                    timeout=300,
                    cwd=Path(__file__).resolve().parents[2],
                )
            except subprocess.TimeoutExpired:
                failures.append(f"{backend}: timed out")
                continue
            pngs = [folder / f"view_{k}.png" for k in range(len(views))]
            if proc.returncode == 0 and all(p.exists() for p in pngs):
                return [p.read_bytes() for p in pngs]
            lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
            failures.append(f"{backend}: {lines[-1] if lines else f'exit {proc.returncode}'}")
    raise RenderError("MuJoCo offscreen rendering failed (" + "; ".join(failures) + ")")


def _draw(request: dict[str, Any]) -> None:
    """In the child process: compile the scene and write ``view_<k>.png`` for each view."""
    import matplotlib.image
    import mujoco
    import numpy as np

    name = request["name"]
    scene_xml = request["scene_xml"].replace("</mujoco>", _SKY + "</mujoco>")
    assets = {f"{name}.xml": request["robot_xml"].encode()}
    model = mujoco.MjModel.from_xml_string(scene_xml, assets)
    views = [View(**v) for v in request["views"]]
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, *(v.width for v in views))
    model.vis.global_.offheight = max(model.vis.global_.offheight, *(v.height for v in views))
    model.vis.quality.offsamples = 8
    model.tendon_width[:] = 0.006  # [m] drawn cable radius, for a page rather than the viewer
    model.tendon_rgba[:] = (0.1, 0.1, 0.12, 1.0)
    data = mujoco.MjData(model)
    out = Path(request["out"])
    renderer = mujoco.Renderer(model, max(v.height for v in views), max(v.width for v in views))
    try:
        for k, view in enumerate(views):
            if (view.width, view.height) != (renderer.width, renderer.height):
                renderer.close()
                renderer = mujoco.Renderer(model, view.height, view.width)
            data.qpos[:7] = view.qpos
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            camera = mujoco.MjvCamera()
            mujoco.mjv_defaultFreeCamera(model, camera)
            if view.lookat is not None:
                camera.lookat[:] = view.lookat
            if view.distance is not None:
                camera.distance = view.distance
            else:
                camera.distance *= 0.95  # the default framing leaves the frame small
            camera.azimuth, camera.elevation = view.azimuth, view.elevation
            renderer.update_scene(data, camera)
            scene = renderer.scene
            if view.ghost is not None:
                _add_ghost(scene, np.asarray(view.ghost), np.asarray(view.ghost_half))
            _add_trail(scene, np.asarray(view.trail, dtype=float).reshape(-1, 3))
            matplotlib.image.imsave(out / f"view_{k}.png", renderer.render(), format="png")
    finally:
        renderer.close()


def _add_ghost(scene: Any, qpos: Any, half: Any) -> None:
    import mujoco
    import numpy as np

    if scene.ngeom >= scene.maxgeom:
        return
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(qpos[3:7], dtype=float))
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_BOX,
        np.asarray(half, dtype=float),
        np.asarray(qpos[:3], dtype=float),
        rot,
        np.array([0.85, 0.35, 0.1, 0.25], dtype=np.float32),
    )
    scene.ngeom += 1


def _add_trail(scene: Any, points: Any) -> None:
    import mujoco
    import numpy as np

    for a, b in zip(points[:-1], points[1:], strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            np.zeros(3),
            np.zeros(3),
            np.eye(3).ravel(),
            np.array([0.85, 0.35, 0.1, 1.0], dtype=np.float32),
        )
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.0025, a, b)
        scene.ngeom += 1


def main(argv: list[str] | None = None) -> int:
    """Command line: draw the shipped model to a PNG, or serve a request (child process)."""
    parser = argparse.ArgumentParser(prog="python -m bench.report.render", description=__doc__)
    parser.add_argument("png", nargs="?", type=Path, help="PNG of the shipped model to write")
    parser.add_argument("--request", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--width", type=int, default=960, help="picture width [px]")
    parser.add_argument("--height", type=int, default=600, help="picture height [px]")
    args = parser.parse_args(argv)
    if args.request is not None:
        _draw(json.loads((args.request / "request.json").read_text()))
        return 0
    if args.png is None:
        parser.error("give the PNG to write")
    view = View([0, 0, 0, 1, 0, 0, 0], args.width, args.height)
    png = render(*shipped_model(), [view])[0]
    args.png.parent.mkdir(parents=True, exist_ok=True)
    args.png.write_bytes(png)
    print(args.png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
