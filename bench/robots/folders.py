"""Where the robot library lies: ``bench/models/``, one folder per robot, package data found
through :mod:`importlib.resources`, so that an installed package reads its own copy from any
working folder."""

from importlib.resources import files
from pathlib import Path

#: The robot library's folder: ``bench/models/`` of the package, one folder per robot.
MODELS_ROOT: Path = Path(str(files("bench").joinpath("models")))
