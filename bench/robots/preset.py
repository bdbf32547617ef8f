"""The shipped preset's model folder: ``python -m bench.robots.preset bench/models/kntu_cdrpm``
writes the KNTU CDRPM's MJCF and scene (:mod:`bench.robots.mjcf`) and its ``robot.toml``
(:func:`bench.robots.caspr.write.preset_robot_toml`). SI units, radians.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bench.robots.caspr.write import preset_robot_toml
from bench.robots.mjcf import write_model
from cdrpm_ref import Robot


def main(argv: list[str] | None = None) -> int:
    """Command line: write the preset's model into a folder (``bench/models/kntu_cdrpm``): its
    MJCF, its scene and its ``robot.toml`` (by the importer's writer,
    :func:`bench.robots.caspr.write.preset_robot_toml`)."""
    parser = argparse.ArgumentParser(
        prog="python -m bench.robots.preset",
        description="Write the MJCF model and robot.toml of the KNTU CDRPM preset (crossed "
        "pairing).",
    )
    parser.add_argument("folder", type=Path, help="output folder, e.g. bench/models/kntu_cdrpm")
    parser.add_argument("--pairing", default="crossed", help="crossed (the preset) or plain")
    args = parser.parse_args(argv)
    paths = write_model(Robot.kntu_cdrpm(pairing=args.pairing), args.folder)
    toml = args.folder / "robot.toml"
    toml.write_text(preset_robot_toml(args.pairing))
    for path in [*paths, toml]:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
