"""The catalogue of bad inputs: every case must be refused by ``cdrpm-bench run`` with exit
status 2, a single stderr line naming what is wrong, and nothing written.

A case is data: ``(id, base, change, args, expected)``.

* ``base`` is ``"open_loop"``, ``"pd"`` or ``"tolerance"`` (a shipped scenario shortened to a
  fraction of a second, see :func:`base_scenario`), whose dotted keys ``change`` sets (the
  value :data:`DELETE` removes a key); or the name of a maker in :data:`MAKERS`, which builds a
  file, a folder or a special file instead.
* ``args`` are extra command-line arguments; ``{out}`` in them is replaced by the results
  folder and ``{tmp}`` by the test's temporary folder.
* ``expected`` is a text the stderr line must contain (the key, or what was found).
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench.scenario import SCENARIO_ROOT

DELETE = object()

_BASES = {
    "open_loop": SCENARIO_ROOT / "open_loop" / "six_dof.toml",
    "pd": SCENARIO_ROOT / "pd" / "six_dof.toml",
    "tolerance": SCENARIO_ROOT / "tolerance" / "ats_assembly.toml",
}


def base_scenario(base: str) -> dict[str, Any]:
    """A shipped scenario as a dict, shortened: 0.1 s runs, a 4-draw, 3-radius sweep."""
    data = tomllib.loads(_BASES[base].read_text())
    if base == "tolerance":
        data["time"]["duration"] = 0.3
        data["trajectory"]["ramp_time"] = 0.2
        data["tolerance"].update(samples=4, radii_fixed=[1e-6, 1e-4, 1e-2])
        data["tolerance"]["radii_moving"] = [1e-6, 1e-4, 1e-2]
    else:
        data["time"]["duration"] = 0.1
        if base == "pd":
            data["trajectory"]["ramp_time"] = 0.05
    return data


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {v!r}")


def to_toml(data: dict[str, Any], prefix: str = "") -> str:
    """TOML text of nested dicts of strings, numbers, booleans and lists."""
    lines = [f"{k} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            lines.append(f"\n[{name}]")
            lines.append(to_toml(v, name + "."))
    return "\n".join(lines) + "\n"


def changed(base: str, change: dict[str, Any]) -> str:
    """The base scenario's TOML with dotted keys set (or deleted)."""
    data = base_scenario(base)
    for dotted, value in change.items():
        *tables, key = dotted.split(".")
        node = data
        for t in tables:
            node = node.setdefault(t, {})
        if value is DELETE:
            node.pop(key, None)
        else:
            node[key] = value
    return to_toml(data)


# ----------------------------------------------------------------------------- makers
def _write(tmp: Path, name: str, data: bytes) -> list[str]:
    (tmp / name).write_bytes(data)
    return [str(tmp / name)]


def _valid(base: str = "open_loop") -> bytes:
    return changed(base, {}).encode()


def _fifo_in_folder(tmp: Path) -> list[str]:
    (tmp / "folder").mkdir()
    (tmp / "folder" / "a.toml").write_bytes(_valid())
    os.mkfifo(tmp / "folder" / "b.toml")
    return [str(tmp / "folder")]


def _fifo(tmp: Path) -> list[str]:
    os.mkfifo(tmp / "pipe.toml")
    return [str(tmp / "pipe.toml")]


def _device(tmp: Path) -> list[str]:
    (tmp / "dev.toml").symlink_to("/dev/zero")
    return [str(tmp / "dev.toml")]


def _broken_link(tmp: Path) -> list[str]:
    (tmp / "link.toml").symlink_to(tmp / "gone.toml")
    return [str(tmp / "link.toml")]


def _empty_folder(tmp: Path) -> list[str]:
    (tmp / "empty").mkdir()
    return [str(tmp / "empty")]


def _no_toml_folder(tmp: Path) -> list[str]:
    (tmp / "notes").mkdir()
    (tmp / "notes" / "readme.txt").write_text("no scenario here\n")
    return [str(tmp / "notes")]


def _folder_named_toml(tmp: Path) -> list[str]:
    (tmp / "set").mkdir()
    (tmp / "set" / "odd.toml").mkdir()
    return [str(tmp / "set")]


def _unreadable(tmp: Path) -> list[str]:
    path = tmp / "locked.toml"
    path.write_bytes(_valid())
    path.chmod(0)
    return [str(path)]


def _valid_file(tmp: Path) -> list[str]:
    return _write(tmp, "good.toml", _valid())


def _valid_reference_only(tmp: Path) -> list[str]:
    text = changed("open_loop", {"engines": ["reference"]})
    return _write(tmp, "refonly.toml", text.encode())


def _valid_tolerance(tmp: Path) -> list[str]:
    return _write(tmp, "ats.toml", _valid("tolerance"))


MAKERS: dict[str, Callable[[Path], list[str]]] = {
    "binary": lambda t: _write(t, "bin.toml", b"kind = \x00\x01\x02\xff\n"),
    "latin1": lambda t: _write(t, "latin.toml", 'description = "caf\xe9"\n'.encode("latin-1")),
    "utf8_bom": lambda t: _write(t, "bom.toml", b"\xef\xbb\xbf" + _valid()),
    "utf16": lambda t: _write(t, "wide.toml", _valid().decode().encode("utf-16")),
    "not_toml": lambda t: _write(t, "syntax.toml", b'kind = "open_loop\n[robot\n'),
    "empty_file": lambda t: _write(t, "empty.toml", b""),
    "too_big": lambda t: _write(t, "big.toml", _valid() + b"#" * (2 << 20) + b"\n"),
    "fifo": _fifo,
    "fifo_in_folder": _fifo_in_folder,
    "device": _device,
    "broken_link": _broken_link,
    "missing": lambda t: [str(t / "nowhere.toml")],
    "empty_folder": _empty_folder,
    "no_toml_folder": _no_toml_folder,
    "folder_named_toml": _folder_named_toml,
    "unreadable": _unreadable,
    "valid": _valid_file,
    "reference_only": _valid_reference_only,
    "valid_tolerance": _valid_tolerance,
}

# a robot whose platform anchors all lie on one line through G (no moment about it)
_COLLINEAR = [[0.1 * (k - 3.5), 0.0, 0.0] for k in range(8)]
_AT_G = [[0.0, 0.0, 0.0]] * 8
_MANY_RADII = [1e-6 * 1.01**k for k in range(1000)]

Case = tuple[str, str, dict[str, Any], list[str], str]

CASES: list[Case] = [
    # ------------------------------------------------------------ the file itself
    ("binary", "binary", {}, [], "binary"),
    ("latin-1", "latin1", {}, [], "not UTF-8"),
    ("utf-8 BOM", "utf8_bom", {}, [], "byte-order mark"),
    ("utf-16", "utf16", {}, [], "UTF-16"),
    ("not TOML", "not_toml", {}, [], "not valid TOML"),
    ("empty file", "empty_file", {}, [], "kind: missing"),
    ("larger than 1 MiB", "too_big", {}, [], "larger than"),
    ("FIFO given", "fifo", {}, [], "FIFO"),
    ("FIFO in a folder", "fifo_in_folder", {}, [], "b.toml: a FIFO"),
    ("character device", "device", {}, [], "character device"),
    ("broken symlink", "broken_link", {}, [], "no such file"),
    ("missing file", "missing", {}, [], "no such file"),
    ("empty folder", "empty_folder", {}, [], "no scenario found"),
    ("folder without toml", "no_toml_folder", {}, [], "no scenario found"),
    ("folder named .toml", "folder_named_toml", {}, [], "odd.toml: a folder"),
    ("unreadable", "unreadable", {}, [], "permission denied"),
    # ------------------------------------------------------------ the command line
    ("--out is a file", "valid", {}, ["--out", "{tmp}/plain_file"], "is not a folder"),
    ("--out/results is a file", "valid", {}, ["--out", "{tmp}/has_file"], "is not a folder"),
    ("--samples 0", "valid_tolerance", {}, ["--samples", "0"], "--samples"),
    ("--samples -5", "valid_tolerance", {}, ["--samples", "-5"], "--samples"),
    ("--samples 1e12", "valid_tolerance", {}, ["--samples", "1000000000000"], "samples"),
    ("--samples > int64", "valid_tolerance", {}, ["--samples", str(2**70)], "samples"),
    ("--samples 1e400", "valid_tolerance", {}, ["--samples", str(10**400)], "samples"),
    ("--wait -1", "valid", {}, ["--wait", "-1"], "--wait"),
    ("no engine selected", "reference_only", {}, ["--engine", "mujoco"], "engines"),
    # ------------------------------------------------------------ top level
    ("kind unknown", "open_loop", {"kind": "bogus"}, [], "kind"),
    ("kind missing", "open_loop", {"kind": DELETE}, [], "kind"),
    ("description empty", "open_loop", {"description": " "}, [], "description"),
    ("unknown top key", "open_loop", {"colour": "red"}, [], "colour"),
    ("gravity length", "open_loop", {"gravity": [0.0, -9.81]}, [], "gravity"),
    ("gravity NaN", "open_loop", {"gravity": [0.0, 0.0, math.nan]}, [], "gravity[2]"),
    ("gravity inf", "open_loop", {"gravity": [math.inf, 0.0, 0.0]}, [], "gravity[0]"),
    ("allow_large a string", "open_loop", {"allow_large": "yes"}, [], "allow_large"),
    ("engines unknown", "open_loop", {"engines": ["reference", "bullet"]}, [], "engines"),
    ("engine method", "tolerance", {"engines.reference.method": "Euler"}, [], "method"),
    ("engine step", "tolerance", {"engines.mujoco.timestep": 3e-4}, [], "timestep"),
    # ------------------------------------------------------------ robot
    ("mass negative", "open_loop", {"robot.mass": -1.0}, [], "robot.mass"),
    ("mass a string", "open_loop", {"robot.mass": "heavy"}, [], "robot.mass"),
    ("mass NaN", "open_loop", {"robot.mass": math.nan}, [], "robot.mass"),
    ("preset unknown", "open_loop", {"robot.preset": "other"}, [], "robot.preset"),
    ("pairing unknown", "open_loop", {"robot.pairing": "diagonal"}, [], "robot.pairing"),
    ("density negative", "open_loop", {"robot.cable_density": -0.1}, [], "cable_density"),
    ("cable_weight a number", "open_loop", {"robot.cable_weight": 1}, [], "robot.cable_weight"),
    ("cable_weight batched", "tolerance", {"robot.cable_weight": True}, [], "robot.cable_weight"),
    (
        "catenary with rigid cables",
        "pd",
        {"engines.reference.cable_model": "catenary"},
        [],
        "engines.reference.cable_model",
    ),
    ("tension_min negative", "open_loop", {"robot.tension_min": -1.0}, [], "tension_min"),
    ("tension_max below min", "open_loop", {"robot.tension_max": 0.0}, [], "tension_max"),
    ("inertia triangle", "open_loop", {"robot.inertia": [0.01, 0.01, 0.05]}, [], "inertia"),
    ("inertia negative", "open_loop", {"robot.inertia": [-1.0, 1.0, 1.0]}, [], "inertia"),
    ("anchors wrong width", "open_loop", {"robot.frame_anchors": [[1.0, 2.0]] * 8}, [], "anchors"),
    # ------------------------------------------------------------ time and sizes
    ("duration zero", "open_loop", {"time.duration": 0.0}, [], "time.duration"),
    ("duration negative", "open_loop", {"time.duration": -1.0}, [], "time.duration"),
    ("duration a string", "open_loop", {"time.duration": "long"}, [], "time.duration"),
    ("duration a boolean", "open_loop", {"time.duration": True}, [], "time.duration"),
    ("duration not whole", "open_loop", {"time.duration": 0.1005}, [], "time.duration"),
    ("sample_dt zero", "open_loop", {"time.sample_dt": 0.0}, [], "time.sample_dt"),
    ("duration 1e5", "open_loop", {"time.duration": 1e5}, [], "allow_large"),
    ("duration 1e9", "open_loop", {"time.duration": 1e9}, [], "allow_large"),
    ("duration 1e300", "open_loop", {"time.duration": 1e300}, [], "allow_large"),
    ("sample_dt 1e-9", "open_loop", {"time.sample_dt": 1e-9}, [], "sample_dt"),
    ("steps 1e8", "open_loop", {"time.duration": 1e4, "time.sample_dt": 0.1}, [], "steps"),
    (
        "1e300 with allow_large",
        "open_loop",
        {"time.duration": 1e300, "allow_large": True},
        [],
        "even with allow_large",
    ),
    # ------------------------------------------------------------ open loop
    ("tensions count", "open_loop", {"open_loop.tensions": [100.0] * 7}, [], "tensions"),
    ("tension above max", "open_loop", {"open_loop.tensions": [6000.0] * 8}, [], "tensions[0]"),
    ("tension a string", "open_loop", {"open_loop.tensions": ["x"] * 8}, [], "tensions[0]"),
    ("open loop with pd", "open_loop", {"pd.kp": 1.0}, [], "pd"),
    ("position length", "open_loop", {"initial.position": [0.0, 0.0]}, [], "initial.position"),
    ("initial unknown key", "open_loop", {"initial.spin": 1.0}, [], "initial.spin"),
    ("disturbance NaN", "open_loop", {"disturbance.force": [math.nan, 0.0, 0.0]}, [], "force"),
    ("tolerance negative", "open_loop", {"comparison.position_tolerance": -1.0}, [], "position"),
    ("compare_until late", "open_loop", {"comparison.compare_until": 9.0}, [], "compare_until"),
    # ------------------------------------------------------------ closed loop
    ("pd plain pairing", "pd", {"robot.pairing": "plain"}, [], "rank 5"),
    ("pd anchors at G", "pd", {"robot.platform_anchors": _AT_G}, [], "rank 3"),
    ("pd collinear anchors", "pd", {"robot.platform_anchors": _COLLINEAR}, [], "rank"),
    ("pd kp negative", "pd", {"pd.kp": -1.0}, [], "pd.kp"),
    ("pd control rate", "pd", {"pd.control_rate": 300.0}, [], "control_rate"),
    ("pd pretension", "pd", {"pd.pretension": 6000.0}, [], "pretension"),
    ("pd feedforward", "pd", {"pd.feedforward": "magic"}, [], "feedforward"),
    ("pd frequency", "pd", {"trajectory.frequency": [-1.0, 0, 0, 0, 0, 0]}, [], "frequency[0]"),
    ("pd duration 1e5", "pd", {"time.duration": 1e5}, [], "allow_large"),
    ("pd with open_loop", "pd", {"open_loop.tensions": [1.0] * 8}, [], "open_loop"),
    # ------------------------------------------------------------ tolerance
    ("samples zero", "tolerance", {"tolerance.samples": 0}, [], "tolerance.samples"),
    ("samples 2e9", "tolerance", {"tolerance.samples": 2_000_000_000}, [], "tolerance.samples"),
    ("samples > int64", "tolerance", {"tolerance.samples": 2**62}, [], "tolerance.samples"),
    ("samples a float", "tolerance", {"tolerance.samples": 2e9}, [], "integer"),
    ("samples 1e400", "tolerance", {"tolerance.samples": 10**400}, [], "tolerance.samples"),
    ("radii empty", "tolerance", {"tolerance.radii_fixed": []}, [], "radii_fixed"),
    ("radii decreasing", "tolerance", {"tolerance.radii_fixed": [1e-3, 1e-4]}, [], "radii"),
    ("percentile 150", "tolerance", {"tolerance.percentile": 150.0}, [], "percentile"),
    ("mode unknown", "tolerance", {"tolerance.mode": "random"}, [], "tolerance.mode"),
    ("tolerance plain", "tolerance", {"robot.pairing": "plain"}, [], "rank 5"),
    (
        "sweep work",
        "tolerance",
        {"tolerance.samples": 50_000, "tolerance.radii_fixed": _MANY_RADII},
        [],
        "draw-steps",
    ),
    (
        "both unequal radii",
        "tolerance",
        {"tolerance.which": ["both"], "tolerance.radii_moving": [1e-3]},
        [],
        "radii_moving",
    ),
]


# ======================================================================================
# Limits that hold, recursion, elastic stiffness, workspace keys (docs/failures.md)
# ======================================================================================
_WORKSPACE = """kind = "workspace"
description = "a grid"
{robot}
[workspace]
orientations = {orientations}
x = [-0.5, 0.5, {nx}]
y = [-0.5, 0.5, {ny}]
z = [-0.5, 0.5, {nz}]
{extra}
"""


def _workspace(
    tmp: Path,
    nx: int,
    ny: int = 1,
    nz: int = 1,
    orientations: int = 1,
    extra: str = "",
    robot: str = '[robot]\npreset = "kntu_cdrpm"',
) -> list[str]:
    """A workspace file of ``orientations x nx x ny x nz`` poses (the y and z counts 1
    unless given, which needs the axis's start and stop equal: then 0)."""
    text = _WORKSPACE.format(
        robot=robot,
        orientations=[[0.0, 0.0, 0.1 * k] for k in range(orientations)],
        nx=nx,
        ny=ny,
        nz=nz,
        extra=extra,
    )
    if ny == 1:
        text = text.replace("y = [-0.5, 0.5, 1]", "y = [0.0, 0.0, 1]")
    if nz == 1:
        text = text.replace("z = [-0.5, 0.5, 1]", "z = [0.0, 0.0, 1]")
    return _write(tmp, "grid.toml", text.encode())


def _shipped(tmp: Path, rel: str, edits: dict[str, str]) -> list[str]:
    """A shipped scenario with whole lines replaced: ``{line start: new line}``."""
    lines = (SCENARIO_ROOT / rel).read_text().splitlines()
    for start, new in edits.items():
        hits = [i for i, ln in enumerate(lines) if ln.startswith(start)]
        assert len(hits) == 1, (rel, start)
        lines[hits[0]] = new
    return _write(tmp, Path(rel).name, ("\n".join(lines) + "\n").encode())


def _effects(tmp: Path, name: str, pd_scenario: str) -> Path:
    """The KNTU cable_effects study, as ``name``, naming ``pd_scenario``."""
    line = {"pd_scenario": f'pd_scenario = "{pd_scenario}"'}
    return Path(_shipped(tmp, "cable_effects/kntu_cdrpm.toml", line)[0]).rename(tmp / name)


def _robot_file_with(tmp: Path, line: str) -> list[str]:
    """An open loop whose robot file carries ``line``."""
    robot = (SCENARIO_ROOT.parent / "models" / "kntu_cdrpm" / "robot.toml").read_text()
    (tmp / "robot.toml").write_text(robot.replace("[robot]\n", f"[robot]\n{line}\n", 1))
    text = changed("open_loop", {"robot": {"file": "robot.toml"}})
    return _write(tmp, "six.toml", text.encode())


_FREE = "open_loop/elastic_free_vibration.toml"
_STEPS = "open_loop/elastic_slack_steps.toml"
_POSITION = "pd/elastic_six_dof_position.toml"
_STIFF = {"cable_stiffness": "cable_stiffness = 1e15"}
_LARGE = 'kind = "open_loop"\nallow_large = true'

MAKERS.update(
    {
        "grid 2e6": lambda t: _workspace(t, 2000, 1000),
        "grid 3e6 over orientations": lambda t: _workspace(t, 1000, 1000, orientations=3),
        "grid 5.6e22 large": lambda t: _workspace(
            t, 40_000_000, 40_000_000, 35_000, extra="allow_large = true"
        ),
        "grid 1e9 large": lambda t: _workspace(t, 1000, 1000, 1000, extra="allow_large = true"),
        "grid over int64 large": lambda t: _workspace(
            t, 2**40, 2**40, 2**40, extra="allow_large = true"
        ),
        "grid 1e400": lambda t: _workspace(t, 10**400, extra="allow_large = true"),
        "grid with stiffness": lambda t: _workspace(
            t, 3, robot='[robot]\npreset = "kntu_cdrpm"\ncable_stiffness = 1e5'
        ),
        "grid with damping": lambda t: _workspace(
            t, 3, robot='[robot]\npreset = "kntu_cdrpm"\ncable_damping = 10.0'
        ),
        "effects names itself": lambda t: [str(_effects(t, "self.toml", "self.toml"))],
        "effects cycle of two": lambda t: [
            str(_effects(t, "b.toml", "a.toml")),
            str(_effects(t, "a.toml", "b.toml")),
        ][1:],
        "stiff held winches": lambda t: _shipped(t, _FREE, _STIFF),
        "stiff position winches": lambda t: _shipped(t, _POSITION, _STIFF),
        "stiff even large": lambda t: _shipped(
            t,
            _FREE,
            {**_STIFF, "duration": "duration = 1000.0", "kind": _LARGE},
        ),
        "step study 900 s": lambda t: _shipped(
            t,
            _STEPS,
            {
                "duration": "duration = 900.0",
                "sample_dt": "sample_dt = 0.01",
                "step_divisions": "step_divisions = [1, 2, 4, 8, 16, 32, 64]",
            },
        ),
        "robot file stiffness": lambda t: _robot_file_with(t, "cable_stiffness = 1e5"),
        "grid just over 1e8": lambda t: _workspace(t, 10**8 + 1, extra="allow_large = true"),
    }
)

CASES += [
    ("grid of 2e6 poses", "grid 2e6", {}, [], "above the limit of 1e+06"),
    ("grid over orientations", "grid 3e6 over orientations", {}, [], "3 orientations"),
    ("grid 5.6e22 with allow_large", "grid 5.6e22 large", {}, [], "even with allow_large"),
    ("grid 1e9 with allow_large", "grid 1e9 large", {}, [], "even with allow_large"),
    ("grid over int64", "grid over int64 large", {}, [], "1.33e+36"),
    ("grid count 1e400", "grid 1e400", {}, [], "~1e+400"),
    ("workspace stiffness", "grid with stiffness", {}, [], "robot.cable_stiffness"),
    ("workspace damping", "grid with damping", {}, [], "robot.cable_damping"),
    ("pd_scenario names itself", "effects names itself", {}, [], "self.toml: pd_scenario: "),
    ("pd_scenario cycle", "effects cycle of two", {}, [], "closes a cycle of pd_scenario"),
    ("EA 1e15 held winches", "stiff held winches", {}, [], "robot.cable_stiffness: 1e+15 N"),
    ("EA 1e15 position winches", "stiff position winches", {}, [], "robot.cable_stiffness"),
    ("EA 1e15 over 1000 s", "stiff even large", {}, [], "even with allow_large"),
    ("step study 900 s to dt/64", "step study 900 s", {}, [], "comparison.step_divisions"),
    ("robot file stiffness", "robot file stiffness", {}, [], "robot.cable_stiffness"),
    ("cable of zero length", "open_loop", {"initial.position": [0.9, 1.9, 0.9]}, [], "cable 1"),
    ("grid of 1e8 + 1 poses", "grid just over 1e8", {}, [], "even with allow_large"),
]

# a pulley at each of the preset's frame anchors, the cable arriving vertically from outside the
# frame; massless cables (cables over pulleys carry no mass)
_CORNERS = [[x, y, z] for x in (1.0, -1.0) for y in (2.0, -2.0) for z in (1.0, -1.0)]
_PULLEYS: dict[str, Any] = {
    "robot.cable_density": 0.0,
    "robot.pulley_fixed_locations": _CORNERS,
    "robot.pulley_entry_vectors": [[0.0, 0.0, -c[2]] for c in _CORNERS],
    "robot.pulley_radii": 0.02,
}


def _pulleys(**change: Any) -> dict[str, Any]:
    return {**_PULLEYS, **{k.replace("__", "."): v for k, v in change.items()}}


MAKERS["grid with pulleys"] = lambda t: _workspace(
    t,
    3,
    robot='[robot]\npreset = "kntu_cdrpm"\ncable_density = 0.0\n'
    + "\n".join(
        f"{k.removeprefix('robot.')} = {v}"
        for k, v in _PULLEYS.items()
        if k != "robot.cable_density"
    ),
)

CASES += [
    ("pulleys in a workspace", "grid with pulleys", {}, [],
     'robot.pulley_fixed_locations: pulleys with kind = "workspace"'),
    ("pulley radius zero", "open_loop", _pulleys(robot__pulley_radii=0.0), [],
     "robot.pulley_radii: cable 0"),
    (
        "pulley radius negative",
        "open_loop",
        _pulleys(robot__pulley_radii=[0.02, 0.02, -0.01, 0.02, 0.02, 0.02, 0.02, 0.02]),
        [],
        "robot.pulley_radii: cable 2: must be a finite length > 0 m",
    ),
    (
        "pulley entry vector zero",
        "open_loop",
        _pulleys(robot__pulley_entry_vectors=[[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 7),
        [],
        "robot.pulley_entry_vectors: cable 0: zero length",
    ),
    (
        "pulley radii missing",
        "open_loop",
        _pulleys(robot__pulley_radii=DELETE),
        [],
        "robot.pulley_radii: missing",
    ),
    (
        "anchor on a swivel axis at home",
        "open_loop",
        _pulleys(robot__pulley_entry_vectors=[[-0.9, -1.9, -0.9]] + [[0.0, 0.0, 1.0]] * 7),
        [],
        "robot.pulley_fixed_locations: at the home pose, cable 0",
    ),
    (
        "anchor on a swivel axis at the initial pose",
        "open_loop",
        _pulleys(initial__position=[0.9, 1.9, 0.0]),
        [],
        "initial.position: at the initial pose, cable 0 (anchor B = (1, 2, 0.1) m): on the "
        "swivel axis",
    ),
    (
        "anchor inside a pulley at the initial pose",
        "open_loop",
        _pulleys(robot__pulley_radii=0.5, initial__position=[1.2, 1.9, 0.9]),
        [],
        "initial.position: at the initial pose, cable 0 (anchor B = (1.3, 2, 1) m): on or "
        "inside its pulley's circle",
    ),
    ("pulleys with cable mass", "open_loop", _pulleys(robot__cable_density=0.007), [],
     "robot.cable_density: 0.007 kg/m over pulleys"),
    ("pulleys on reference RK4", "open_loop", _pulleys(engines=DELETE, **{
        "engines.reference.method": "RK4"}), [], "engines.reference.method"),
    ("pulleys in a tolerance study", "tolerance", _pulleys(), [],
     'robot.pulley_fixed_locations: pulleys with kind = "tolerance"'),
]  # fmt: skip
# ======================================================================================


def build(case: Case, tmp: Path) -> tuple[list[str], Path]:
    """The command-line arguments of a case (after ``run``) and its results folder."""
    name, base, change, args, _ = case
    out = tmp / "out"
    if base in MAKERS:
        paths = MAKERS[base](tmp)
    else:
        file = tmp / (re.sub(r"\W+", "_", name).strip("_") + ".toml")
        file.write_text(changed(base, change))
        paths = [str(file)]
    (tmp / "plain_file").write_text("not a folder\n")
    (tmp / "has_file").mkdir()
    (tmp / "has_file" / "results").write_text("not a folder\n")
    extra = [a.format(out=out, tmp=tmp) for a in args]
    if "--out" not in extra:
        extra += ["--out", str(out)]
    return [*paths, *extra], out


# =============================================================================================
# Hostile names, XML, paths and outputs. Robot names go through ``run`` (in CASES); the other
# commands' cases, ``mjcf``, ``report``, ``import-caspr`` and ``perf``, are COMMAND_CASES:
# ``(id, maker, expected)``, the maker writing what it needs under the test's temporary folder
# and returning the whole command line after ``cdrpm-bench``. tests/test_hostile_io.py runs
# them from that folder (so that ``mjcf`` without ``--out`` would write there), each refused
# with exit status 2, one stderr line holding ``expected``, and nothing written. The cases in
# UNPRIVILEGED run without root's file-access capabilities (a read-only folder binds root
# only then).
# =============================================================================================
ROOT = SCENARIO_ROOT.parents[1]
_PRESET_FILE = ROOT / "bench" / "models" / "kntu_cdrpm" / "robot.toml"
CASPR_SOURCE = ROOT / "bench" / "models" / "acrobot" / "caspr"
_RESULTS = ROOT / "reports" / "results"
_LONG_NAME = "r" * 65


def _robot_file_named(name: str) -> Callable[[Path], list[str]]:
    """A robot file (the preset's, renamed) and a scenario that names it."""

    def make(tmp: Path) -> list[str]:
        robot = tomllib.loads(_PRESET_FILE.read_text())
        robot["robot"]["name"] = name
        (tmp / "robot.toml").write_text(to_toml(robot))
        text = changed("open_loop", {"robot": DELETE, "robot.file": "robot.toml"})
        return _write(tmp, "uses_file.toml", text.encode())

    return make


MAKERS.update(
    {
        "robot_file_dotdot": _robot_file_named("../../x"),
        "robot_file_space": _robot_file_named("my robot"),
    }
)

CASES += [
    ("name ../../x", "open_loop", {"robot.name": "../../x"}, [], "robot.name"),
    ("name absolute", "open_loop", {"robot.name": "/tmp/x"}, [], "robot.name"),
    ("name a-->b", "open_loop", {"robot.name": "a-->b"}, [], "robot.name"),
    ("name a--b", "open_loop", {"robot.name": "a--b"}, [], "robot.name"),
    ("name newline", "open_loop", {"robot.name": "a\nb"}, [], "robot.name"),
    ("name quote", "open_loop", {"robot.name": 'a"b'}, [], "robot.name"),
    ("name <", "open_loop", {"robot.name": "a<b"}, [], "robot.name"),
    ("name &", "open_loop", {"robot.name": "a&b"}, [], "robot.name"),
    ("name empty", "open_loop", {"robot.name": ""}, [], "robot.name: empty"),
    ("name 65 characters", "open_loop", {"robot.name": _LONG_NAME}, [], "65 characters"),
    ("name leading dot", "open_loop", {"robot.name": ".hidden"}, [], "robot.name"),
    ("name trailing -", "open_loop", {"robot.name": "x-"}, [], "robot.name"),
    ("name non-ASCII", "open_loop", {"robot.name": "rob\u00f6t"}, [], "robot.name"),
    ("name a number", "open_loop", {"robot.name": 7}, [], "robot.name"),
    ("robot file name ../../x", "robot_file_dotdot", {}, [], "robot.toml: robot.name"),
    ("robot file name with a space", "robot_file_space", {}, [], "robot.toml: robot.name"),
]


def _scenario(tmp: Path, change: dict[str, Any] | None = None) -> str:
    """A valid open-loop scenario file (with keys changed), its path."""
    return _write(tmp, "scenario.toml", changed("open_loop", change or {}).encode())[0]


def _plain_file(tmp: Path) -> Path:
    (tmp / "plain_file").write_text("not a folder\n")
    return tmp / "plain_file"


def _folder_with(tmp: Path, name: str, kind: str = "folder") -> Path:
    """A folder ``out`` holding ``name`` as a folder, a FIFO or a regular file."""
    out = tmp / "out"
    out.mkdir()
    if kind == "folder":
        (out / name).mkdir()
    elif kind == "fifo":
        os.mkfifo(out / name)
    else:
        (out / name).write_text("an earlier file\n")
    return out


def _read_only(tmp: Path) -> Path:
    (tmp / "locked").mkdir()
    (tmp / "locked").chmod(0o555)
    return tmp / "locked"


def _caspr(tmp: Path, edit: Callable[[Path], None] | None = None) -> str:
    """A copy of a shipped CASPR model folder (ACROBOT), changed by ``edit``."""
    folder = tmp / "caspr"
    folder.mkdir()
    for path in sorted(CASPR_SOURCE.iterdir()):
        (folder / path.name).write_bytes(path.read_bytes())
    if edit is not None:
        edit(folder)
    return str(folder)


def _replace(name: str, old: str, new: str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        path = folder / name
        text = path.read_text()
        assert old in text, (name, old)
        path.write_text(text.replace(old, new, 1))

    return edit


def _fifo_named(name: str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        (folder / name).unlink()
        os.mkfifo(folder / name)

    return edit


def _folder_named(name: str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        (folder / name).unlink()
        (folder / name).mkdir()

    return edit


def _licence(data: bytes) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        (folder / "LICENSE").write_bytes(data)

    return edit


def _renamed(prefix: str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        for part in ("bodies", "cables"):
            (folder / f"ACROBOT_{part}.xml").rename(folder / f"{prefix}_{part}.xml")

    return edit


_DTD = '<!DOCTYPE bodies_system SYSTEM "../../../../templates/bodies.dtd">'
_CABLES_DTD = '<!DOCTYPE cables SYSTEM "../../../../templates/cables.dtd">'
_LAUGHS = (
    '<!DOCTYPE bodies_system [<!ENTITY lol "lol">'
    + "".join(
        f'<!ENTITY lol{i} "' + ("&lol;" if i == 1 else f"&lol{i - 1};") * 10 + '">'
        for i in range(1, 10)
    )
    + "]>"
)
_EXTERNAL = '<!DOCTYPE bodies_system [<!ENTITY secret SYSTEM "file:///etc/hostname">]>'
_MASS = "<mass>1.0</mass>"
_LATIN1 = "caf\xe9\n".encode("latin-1")
_BIG_COMMENT = "<!--" + "x" * (1 << 20) + "-->"


def _both(*edits: Callable[[Path], None]) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        for one in edits:
            one(folder)

    return edit


CommandCase = tuple[str, Callable[[Path], list[str]], str]

COMMAND_CASES: list[CommandCase] = [
    # ------------------------------------------------------------ mjcf
    (
        "mjcf name ../../x, no --out",
        lambda t: ["mjcf", *_robot_file_named("../../x")(t)],
        "robot.toml: robot.name",
    ),
    (
        "mjcf absolute name, no --out",
        lambda t: ["mjcf", _scenario(t, {"robot.name": str(t / "elsewhere")})],
        "robot.name",
    ),
    (
        "mjcf name a--b",
        lambda t: ["mjcf", _scenario(t, {"robot.name": "a--b"}), "--out", str(t / "m")],
        "robot.name",
    ),
    (
        "mjcf --out is a file",
        lambda t: ["mjcf", _scenario(t), "--out", str(_plain_file(t))],
        "exists and is not a folder",
    ),
    (
        "mjcf --out under a file",
        lambda t: ["mjcf", _scenario(t), "--out", str(_plain_file(t) / "sub")],
        "plain_file is not a folder",
    ),
    (
        "mjcf scene.xml is a folder",
        lambda t: ["mjcf", _scenario(t), "--out", str(_folder_with(t, "scene.xml"))],
        "scene.xml is a folder",
    ),
    (
        "mjcf robot file is a FIFO",
        lambda t: [
            "mjcf",
            _scenario(t),
            "--out",
            str(_folder_with(t, "kntu_cdrpm_plain.xml", "fifo")),
        ],
        "not a regular file",
    ),
    (
        "mjcf --out read-only",
        lambda t: ["mjcf", _scenario(t), "--out", str(_read_only(t) / "m")],
        "permission denied",
    ),
    # ------------------------------------------------------------ report
    (
        "report --out is a file",
        lambda t: ["report", str(_RESULTS), "--out", str(_plain_file(t))],
        "exists and is not a folder",
    ),
    (
        "report --out under a file",
        lambda t: ["report", str(_RESULTS), "--out", str(_plain_file(t) / "sub")],
        "plain_file is not a folder",
    ),
    (
        "report index.html is a folder",
        lambda t: ["report", str(_RESULTS), "--out", str(_folder_with(t, "index.html"))],
        "index.html is a folder",
    ),
    (
        "report --out read-only",
        lambda t: ["report", str(_RESULTS), "--out", str(_read_only(t))],
        "permission denied",
    ),
    # ------------------------------------------------------------ import-caspr: outputs
    (
        "import-caspr --out is a file",
        lambda t: ["import-caspr", _caspr(t), "--out", str(_plain_file(t))],
        "exists and is not a folder",
    ),
    (
        "import-caspr --out under a file",
        lambda t: ["import-caspr", _caspr(t), "--out", str(_plain_file(t) / "sub")],
        "plain_file is not a folder",
    ),
    (
        "import-caspr robot.toml is a folder",
        lambda t: [
            "import-caspr",
            _caspr(t),
            "--out",
            str(_folder_with(t, "robot.toml")),
            "--force",
        ],
        "robot.toml is a folder",
    ),
    (
        "import-caspr over an earlier import",
        lambda t: ["import-caspr", _caspr(t), "--out", str(_folder_with(t, "robot.toml", "file"))],
        "--force replaces it",
    ),
    (
        "import-caspr --out read-only",
        lambda t: ["import-caspr", _caspr(t), "--out", str(_read_only(t))],
        "permission denied",
    ),
    # ------------------------------------------------------------ import-caspr: inputs
    (
        "LICENSE latin-1",
        lambda t: [
            "import-caspr",
            _caspr(t, _licence(_LATIN1)),
            "--out",
            str(t / "o"),
        ],
        "LICENSE: not UTF-8",
    ),
    (
        "LICENSE binary",
        lambda t: ["import-caspr", _caspr(t, _licence(b"BSD\x00\x01")), "--out", str(t / "o")],
        "LICENSE: a binary file",
    ),
    (
        "bodies a FIFO",
        lambda t: [
            "import-caspr",
            _caspr(t, _fifo_named("ACROBOT_bodies.xml")),
            "--out",
            str(t / "o"),
        ],
        "ACROBOT_bodies.xml: a FIFO",
    ),
    (
        "cables a FIFO",
        lambda t: [
            "import-caspr",
            _caspr(t, _fifo_named("ACROBOT_cables.xml")),
            "--out",
            str(t / "o"),
        ],
        "ACROBOT_cables.xml: a FIFO",
    ),
    (
        "bodies a folder",
        lambda t: [
            "import-caspr",
            _caspr(t, _folder_named("ACROBOT_bodies.xml")),
            "--out",
            str(t / "o"),
        ],
        "ACROBOT_bodies.xml: a folder",
    ),
    (
        "bodies over 1 MiB",
        lambda t: [
            "import-caspr",
            _caspr(t, _replace("ACROBOT_bodies.xml", _DTD, _DTD + _BIG_COMMENT)),
            "--out",
            str(t / "o"),
        ],
        "larger than",
    ),
    (
        "billion laughs",
        lambda t: [
            "import-caspr",
            _caspr(t, _replace("ACROBOT_bodies.xml", _DTD, _LAUGHS)),
            "--out",
            str(t / "o"),
        ],
        "<!ENTITY lol>",
    ),
    (
        "external entity",
        lambda t: [
            "import-caspr",
            _caspr(
                t,
                _both(
                    _replace("ACROBOT_bodies.xml", _DTD, _EXTERNAL),
                    _replace("ACROBOT_bodies.xml", _MASS, "<mass>&secret;</mass>"),
                ),
            ),
            "--out",
            str(t / "o"),
        ],
        "<!ENTITY secret>",
    ),
    (
        "entity in the cables file",
        lambda t: [
            "import-caspr",
            _caspr(
                t,
                _replace("ACROBOT_cables.xml", _CABLES_DTD, '<!DOCTYPE cables [<!ENTITY n "1">]>'),
            ),
            "--out",
            str(t / "o"),
        ],
        "ACROBOT_cables.xml: <!ENTITY n>",
    ),
    (
        "undefined entity",
        lambda t: [
            "import-caspr",
            _caspr(t, _replace("ACROBOT_bodies.xml", _MASS, "<mass>&one;</mass>")),
            "--out",
            str(t / "o"),
        ],
        "undefined entity",
    ),
    (
        "bodies not well-formed",
        lambda t: [
            "import-caspr",
            _caspr(t, _replace("ACROBOT_bodies.xml", _MASS, "<mass>1.0</mas>")),
            "--out",
            str(t / "o"),
        ],
        "not well-formed",
    ),
    (
        "prefix gives a name too long",
        lambda t: ["import-caspr", _caspr(t, _renamed("R" * 70)), "--out", str(t / "o")],
        "file name: 70 characters",
    ),
    # ------------------------------------------------------------ perf
    (
        "perf --out is a file",
        lambda t: ["perf", "--quick", "--out", str(_plain_file(t))],
        "exists and is not a folder",
    ),
    (
        "perf perf.json is a folder",
        lambda t: ["perf", "--quick", "--out", str(_folder_with(t, "perf.json"))],
        "perf.json is a folder",
    ),
]

#: Cases run without root's file-access capabilities (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH).
UNPRIVILEGED = frozenset(c[0] for c in COMMAND_CASES if c[0].endswith("read-only"))


# ======================================================================================
# Calibration: a scenario of measured data and its CSV file (docs/scenarios.md, "Calibration")
# ======================================================================================
_CALIBRATION = """kind = "calibration"
description = "external calibration of measured data"
[robot]
preset = "kntu_cdrpm"
pairing = "crossed"
[calibration]
method = "external"
identify = ["frame_anchors", "platform_anchors", "offsets"]
reading_noise = 1e-5
pose_noise = 2e-5
angle_noise = 2e-5
measurements = "data.csv"
"""


def calibration_rows(count: int = 12) -> list[list[str]]:
    """A measurements file as rows of cells: the header, then ``count`` poses of the crossed
    KNTU drawing, its readings the drawing's lengths (offsets 0)."""
    import numpy as np

    from cdrpm_ref import Robot
    from cdrpm_ref.calibration import KinematicParameters, box_poses, predicted_readings

    robot = Robot.kntu_cdrpm(pairing="crossed")
    drawing = KinematicParameters.drawing(robot.frame_anchors, robot.platform_anchors)
    pos, quat = box_poses(count, np.array([-0.3] * 3), np.array([0.3] * 3), 0.3, seed=5)
    readings = predicted_readings(drawing, pos, quat)
    header = ["x", "y", "z", "qw", "qx", "qy", "qz"] + [f"L{i + 1}" for i in range(8)]
    return [header] + [
        [repr(float(v)) for v in (*p, *q, *r)] for p, q, r in zip(pos, quat, readings, strict=False)
    ]


def _calibration(
    edit: Callable[[list[list[str]]], list[list[str]]] | None = None,
    change: dict[str, str] | None = None,
    data: bytes | None = None,
) -> Callable[[Path], list[str]]:
    """A calibration scenario and its ``data.csv``: the rows edited by ``edit``, whole lines of
    the scenario replaced by ``change`` (``{line start: new line}``), or the file's bytes."""

    def make(tmp: Path) -> list[str]:
        rows = calibration_rows()
        if edit is not None:
            rows = edit(rows)
        text = data if data is not None else ("\n".join(",".join(r) for r in rows) + "\n").encode()
        (tmp / "data.csv").write_bytes(text)
        lines = _CALIBRATION.splitlines()
        for start, new in (change or {}).items():
            hits = [i for i, ln in enumerate(lines) if ln.startswith(start)]
            if hits:
                lines[hits[0]] = new
            else:
                lines.append(new)
        return _write(tmp, "cal.toml", ("\n".join(lines) + "\n").encode())

    return make


def _drop_column(name: str) -> Callable[[list[list[str]]], list[list[str]]]:
    def edit(rows: list[list[str]]) -> list[list[str]]:
        j = rows[0].index(name)
        return [r[:j] + r[j + 1 :] for r in rows]

    return edit


def _add_column(rows: list[list[str]]) -> list[list[str]]:
    return [rows[0] + ["temperature"]] + [r + ["20.0"] for r in rows[1:]]


def _cell(row: int, column: str, value: str) -> Callable[[list[list[str]]], list[list[str]]]:
    def edit(rows: list[list[str]]) -> list[list[str]]:
        rows[row][rows[0].index(column)] = value
        return rows

    return edit


MAKERS.update(
    {
        "calibration": _calibration(_drop_column("L8")),
        "calibration extra column": _calibration(_add_column),
        "calibration no pose columns": _calibration(_drop_column("qz")),
        "calibration text cell": _calibration(_cell(2, "L2", "abc")),
        "calibration nan cell": _calibration(_cell(3, "L5", "nan")),
        "calibration inf cell": _calibration(_cell(4, "y", "inf")),
        "calibration short row": _calibration(lambda rows: rows[:5] + [rows[5][:-1]] + rows[6:]),
        "calibration few poses": _calibration(lambda rows: rows[:7]),
        "calibration quaternion": _calibration(_cell(2, "qw", "1.5")),
        "calibration latin-1": _calibration(data=b"x,y,z\n# caf\xe9\n"),
        "calibration missing file": _calibration(
            change={"measurements": 'measurements = "gone.csv"'}
        ),
        "calibration unknown key": _calibration(change={"angle_noise": "colour = 1.0"}),
        "calibration method": _calibration(change={"method": 'method = "bundle"'}),
        "calibration noise a string": _calibration(
            change={"reading_noise": 'reading_noise = "low"'}
        ),
        "calibration noise zero": _calibration(change={"reading_noise": "reading_noise = 0.0"}),
        "calibration group": _calibration(
            change={"identify": 'identify = ["frame_anchors", "pulleys"]'}
        ),
        "calibration offsets left out": _calibration(
            change={"identify": 'identify = ["frame_anchors"]'}
        ),
        "calibration top key": _calibration(
            change={"kind": 'kind = "calibration"\ngravity = [0.0, 0.0, -9.81]'}
        ),
    }
)

# first in the catalogue, so that the labelled way that stands for the others through the
# console script stays the last one of the limits (test_failures.py: BY_SCRIPT)
CASES[:0] = [
    ("calibration missing column", "calibration", {}, [], "data.csv: column 'L8': missing"),
    ("calibration extra column", "calibration extra column", {}, [], "'temperature': unexpected"),
    ("calibration pose column", "calibration no pose columns", {}, [], "column 'qz': missing"),
    ("calibration text cell", "calibration text cell", {}, [], "line 3, column L2: 'abc'"),
    ("calibration NaN cell", "calibration nan cell", {}, [], "line 4, column L5: nan"),
    ("calibration inf cell", "calibration inf cell", {}, [], "line 5, column y: inf"),
    ("calibration short row", "calibration short row", {}, [], "line 6: 14 cells, expected 15"),
    (
        "calibration fewer readings",
        "calibration few poses",
        {},
        [],
        "6 poses give 48 readings, fewer than the 56 parameters",
    ),
    ("calibration quaternion norm", "calibration quaternion", {}, [], "line 3: quaternion"),
    ("calibration CSV latin-1", "calibration latin-1", {}, [], "data.csv: not UTF-8"),
    ("calibration no CSV", "calibration missing file", {}, [], "gone.csv: no such file"),
    ("calibration unknown key", "calibration unknown key", {}, [], "calibration.colour"),
    ("calibration method", "calibration method", {}, [], "calibration.method"),
    ("calibration noise string", "calibration noise a string", {}, [], "calibration.reading_noise"),
    ("calibration noise zero", "calibration noise zero", {}, [], "reading_noise: 0 m, must be > 0"),
    ("calibration group", "calibration group", {}, [], "calibration.identify[1]"),
    ("calibration offsets", "calibration offsets left out", {}, [], "calibration.identify"),
    ("calibration top key", "calibration top key", {}, [], "gravity: not part of"),
]
