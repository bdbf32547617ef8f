"""Pictures of the robot, rendered offscreen by MuJoCo from an MJCF scene.

MuJoCo picks its OpenGL backend once, when it is first imported, from ``MUJOCO_GL``; in
``cdrpm-bench all`` the engines have imported it long before the report is built. So the
pictures are drawn in a child process (``python -m bench.robots.draw``, the only module that draws)
started with ``MUJOCO_GL=osmesa`` (Mesa's software renderer, Debian's ``libosmesa6``: no GPU,
no display), falling back to ``egl`` (``libegl-mesa0``). A crash of the GL stack then costs a
picture, not the report, and the report itself never imports MuJoCo.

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

from bench.robots.folders import MODELS_ROOT
from cdrpm_ref import CdrpmError

#: The shipped model: the robot file and the scene that includes it.
MODEL_DIR = MODELS_ROOT / "kntu_cdrpm"

#: OpenGL backends tried in turn when ``MUJOCO_GL`` is not set: software first.
BACKENDS = ("osmesa", "egl")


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
        points: (P, 3) points in A [m] drawn as small spheres (a workspace's boundary), or
            empty.
        point_radius: radius of those spheres [m].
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
    points: list[list[float]] = field(default_factory=list)
    point_radius: float = 0.015


def shipped_model() -> tuple[str, str, str]:
    """The shipped MJCF: (model name, robot file text, scene file text), read from the
    package data ``bench/models/kntu_cdrpm/`` (``tests/test_models.py`` keeps it the preset's
    generated model)."""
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
                    [sys.executable, "-m", "bench.robots.draw", "--request", tmp],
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


def main(argv: list[str] | None = None) -> int:
    """Command line: draw the shipped model to a PNG."""
    parser = argparse.ArgumentParser(prog="python -m bench.report.render", description=__doc__)
    parser.add_argument("png", nargs="?", type=Path, help="PNG of the shipped model to write")
    parser.add_argument("--width", type=int, default=960, help="picture width [px]")
    parser.add_argument("--height", type=int, default=600, help="picture height [px]")
    args = parser.parse_args(argv)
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
