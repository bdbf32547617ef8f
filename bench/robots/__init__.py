"""Robots as files: the MJCF model of a robot, the CASPR importer, the robot library's
scenarios, the preset's model folder and the drawing child process.

The robot library itself, one folder per robot, is package data (``bench/models/``), found
through :mod:`importlib.resources` so that an installed package reads its own copy from any
working folder.
"""

from importlib.resources import files
from pathlib import Path

#: The robot library's folder: ``bench/models/`` of the package, one folder per robot.
MODELS_ROOT: Path = Path(str(files("bench").joinpath("models")))
