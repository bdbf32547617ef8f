"""MuJoCo's offscreen drawing of an MJCF scene: the child process behind the report's
pictures (:func:`bench.report.render.render`).

The report never imports MuJoCo: it writes a request (the scene, the robot file and the
views) to a folder and runs ``python -m bench.robots.draw --request FOLDER`` with ``MUJOCO_GL`` set
to the backend to try; this module compiles the scene and writes ``view_<k>.png`` per view
there. A view is the dictionary of :class:`bench.report.render.View`'s fields: the platform's
``qpos`` (G in A [m], then the quaternion of B in A, ``[w, x, y, z]``), the picture's size
[px], the camera (``lookat`` in A [m], ``distance`` [m], ``azimuth`` and ``elevation``
[deg]), an optional ghost pose with its box ``ghost_half`` [m], a ``trail`` of points in
A [m], and ``points`` in A [m] drawn as spheres of ``point_radius`` [m] (a point cloud, such
as a workspace's boundary).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from PIL import Image  # the pictures written without importing matplotlib

# A light sky behind the robot, so that the dark cables read on a page.
_SKY = (
    '  <asset><texture name="report_sky" type="skybox" builtin="gradient"'
    ' rgb1="1 1 1" rgb2="0.86 0.89 0.93" width="64" height="64"/></asset>\n'
)


def draw(request: dict[str, Any]) -> None:
    """Compile the request's scene and write ``view_<k>.png`` for each view in its ``out``.

    Args:
        request: ``name`` (stem of the robot file the scene includes), ``robot_xml``,
            ``scene_xml``, ``views`` (one dictionary per picture, see the module docstring)
            and ``out`` (the folder to write to).
    """
    name = request["name"]
    scene_xml = request["scene_xml"].replace("</mujoco>", _SKY + "</mujoco>")
    assets = {f"{name}.xml": request["robot_xml"].encode()}
    model = mujoco.MjModel.from_xml_string(scene_xml, assets)
    views = request["views"]
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, *(v["width"] for v in views))
    model.vis.global_.offheight = max(model.vis.global_.offheight, *(v["height"] for v in views))
    model.vis.quality.offsamples = 8
    model.tendon_width[:] = 0.006  # [m] drawn cable radius, for a page rather than the viewer
    model.tendon_rgba[:] = (0.1, 0.1, 0.12, 1.0)
    data = mujoco.MjData(model)
    out = Path(request["out"])
    height, width = max(v["height"] for v in views), max(v["width"] for v in views)
    renderer = mujoco.Renderer(model, height, width)
    try:
        for k, view in enumerate(views):
            if (view["width"], view["height"]) != (renderer.width, renderer.height):
                renderer.close()
                renderer = mujoco.Renderer(model, view["height"], view["width"])
            data.qpos[:7] = view["qpos"]
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            camera = mujoco.MjvCamera()
            mujoco.mjv_defaultFreeCamera(model, camera)
            if view["lookat"] is not None:
                camera.lookat[:] = view["lookat"]
            if view["distance"] is not None:
                camera.distance = view["distance"]
            else:
                camera.distance *= 0.95  # the default framing leaves the frame small
            camera.azimuth, camera.elevation = view["azimuth"], view["elevation"]
            renderer.update_scene(data, camera)
            scene = renderer.scene
            # no shadows: in software (OSMesa) they are 85 % of a picture's drawing time, and
            # at this size they barely show
            scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            if view["ghost"] is not None:
                _add_ghost(scene, np.asarray(view["ghost"]), np.asarray(view["ghost_half"]))
            _add_trail(scene, np.asarray(view["trail"], dtype=float).reshape(-1, 3))
            _add_points(
                scene,
                np.asarray(view.get("points", []), dtype=float).reshape(-1, 3),
                float(view.get("point_radius", 0.015)),
            )
            Image.fromarray(renderer.render()).save(out / f"view_{k}.png", format="png")
    finally:
        renderer.close()


def _add_ghost(scene: Any, qpos: Any, half: Any) -> None:
    """A translucent box of half sizes ``half`` [m] at the pose ``qpos`` (7,)."""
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
    """Thin capsules joining consecutive points (K, 3) in A [m]."""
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


def _add_points(scene: Any, points: Any, radius: float) -> None:
    """Spheres of ``radius`` [m] at the points (P, 3) in A [m], coloured by height (z), as
    many as the scene holds."""
    if len(points) == 0:
        return
    z = points[:, 2]
    span = float(np.ptp(z)) or 1.0
    for p, h in zip(points, (z - z.min()) / span, strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        rgba = np.array([0.15 + 0.7 * h, 0.45, 0.85 - 0.6 * h, 0.85], dtype=np.float32)
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.full(3, radius),
            np.asarray(p, dtype=float),
            np.eye(3).ravel(),
            rgba,
        )
        scene.ngeom += 1


def main(argv: list[str] | None = None) -> int:
    """Command line of the child process: serve one request folder."""
    parser = argparse.ArgumentParser(prog="python -m bench.robots.draw", description=__doc__)
    parser.add_argument("--request", type=Path, required=True, help="folder of request.json")
    args = parser.parse_args(argv)
    draw(json.loads((args.request / "request.json").read_text()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
