"""``cdrpm-bench validate ROBOT``: the standard checks of one robot (bench/runner/validate.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from console import in_process, script

from bench.robots.checks import CHECKS, NEEDS_BALANCE
from bench.robots.folders import MODELS_ROOT
from bench.runner.validate import resolve, validate, verdict
from cdrpm_ref import CdrpmError

ACROBOT = MODELS_ROOT / "acrobot"


def _weak_acrobot(folder: Path) -> Path:
    """The acrobot with 1 N cables: eight of them cannot hold its 9.81 N at home."""
    folder.mkdir(parents=True)
    text = (ACROBOT / "robot.toml").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("tension_max = "))
    path = folder / "robot.toml"
    path.write_text(text.replace(line, "tension_max = " + str([1.0] * 8)))
    return path


def test_a_caspr_folder_is_imported_and_every_check_passes(tmp_path: Path) -> None:
    """The acrobot's CASPR sources, quick, on two engines (the command's flags, exit statuses
    and report are checked through the console script below): imported as
    import-caspr does, every check generated, run and passed, the verdicts recorded with their
    figures within their bounds."""
    out = tmp_path / "v"
    status, record = validate(str(ACROBOT / "caspr"), out, ["reference", "mujoco"], quick=True)
    assert status == 0
    assert json.loads((out / "validation.json").read_text()) == record
    assert record["engines"] == ["reference", "mujoco"]
    assert record["robot"]["as"] == "CASPR folder"
    assert record["robot"]["name"] == "acrobot"
    assert record["quick"] is True
    assert (out / "robot" / "robot.toml").is_file()
    assert [v["check"] for v in record["verdicts"]] == list(CHECKS)
    for v in record["verdicts"]:
        if v["check"] in ("elastic_free_vibration", "pulleys"):  # rigid cables, no pulleys
            assert v["status"] == "not run", v
            assert v["reason"].startswith(("the robot's cables are rigid", "the robot has no")), v
            continue
        assert v["status"] == "pass", v
        if v["figure"] is not None:
            assert v["figure"] <= v["bound"], v


@pytest.mark.slow
def test_a_library_robot_failing_one_check_exits_1(tmp_path: Path) -> None:
    """The KNTU by its library name, --quick, the reference engine alone (--engine), three
    checks (--check; every check of a robot runs in the CASPR folder's test above): a PD
    circle relative to its size drives a cable slack inside the cable-effects window, where
    the sag model has no catenary to compute; that check fails with the error's line, the
    others pass, those not selected read not run, the exit status is 1 and the report still
    comes."""
    out = tmp_path / "v"
    selected = ("static_balance", "pd_circle", "cable_effects")
    checks = [arg for check in selected for arg in ("--check", check)]
    proc = script("validate", "kntu_cdrpm", "--quick", "--engine", "reference", *checks,
                  "--out", str(out))  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    record = json.loads((out / "validation.json").read_text())
    assert record["robot"]["as"] == "library name"
    status = {v["check"]: v["status"] for v in record["verdicts"]}
    expected = dict.fromkeys(CHECKS, "not run") | dict.fromkeys(selected, "pass")
    assert status == expected | {"cable_effects": "fail"}
    failed = next(v for v in record["verdicts"] if v["check"] == "cable_effects")
    assert failed["reason"].startswith("error while running: CdrpmError: tensions: ")
    assert f"fail     cable_effects: {failed['reason']}" in proc.stdout.splitlines()
    html = (out / "index.html").read_text()
    assert "<h1>cdrpm-bench: kntu_cdrpm_crossed</h1>" in html  # the robot file's name
    assert "Quick: shorter runs" in html
    assert (out / "report.pdf").read_bytes().startswith(b"%PDF")


@pytest.mark.slow
def test_a_robot_file_with_elastic_cables_gets_the_elastic_check(tmp_path: Path) -> None:
    """A robot.toml (the acrobot's, with a [cables] table giving an EA of 2e4 N), two checks
    selected (``--check``, given through the console script below): the elastic free
    vibration is generated, every engine agrees on it and its measured frequencies are the
    modal ones; the static balance runs as before; the checks not selected read not run and
    run nothing."""
    folder = tmp_path / "elastic"
    folder.mkdir()
    text = (ACROBOT / "robot.toml").read_text() + "\n[cables]\nstiffness = 2e4   # N, EA\n"
    (folder / "robot.toml").write_text(text)
    out = tmp_path / "v"
    status, record = validate(str(folder / "robot.toml"), out, quick=True,
                              checks=["static_balance", "elastic_free_vibration"])  # fmt: skip
    assert status == 0
    assert record["robot"]["as"] == "robot.toml"
    verdicts = {v["check"]: v for v in record["verdicts"]}
    elastic = verdicts["elastic_free_vibration"]
    assert elastic["status"] == "pass", elastic
    assert elastic["figure"] <= elastic["bound"]
    summary = json.loads(
        (out / "results" / "acrobot.elastic_free_vibration" / "summary.json").read_text()
    )
    assert set(summary["comparisons"]) == {"mujoco_vs_reference", "pinocchio_vs_reference"}
    assert summary["modal"]["measured"], "the frequencies were measured"
    assert verdicts["static_balance"]["status"] == "pass"
    assert verdicts["pulleys"]["status"] == "not run"
    for check in set(CHECKS) - {"static_balance", "elastic_free_vibration"}:  # --check
        assert verdicts[check]["status"] == "not run", check
        assert not (out / "results" / f"acrobot.{check}").exists(), check
    assert verdicts["pd_circle"]["reason"] == "not selected (--check)"


def test_the_robot_is_a_file_a_folder_a_caspr_folder_or_a_library_name(tmp_path: Path) -> None:
    assert resolve(str(ACROBOT / "robot.toml"), tmp_path).folder == ACROBOT.resolve()
    assert resolve(str(ACROBOT), tmp_path).kind == "robot.toml"
    assert resolve("acrobot", tmp_path).folder == ACROBOT
    caspr = resolve(str(ACROBOT / "caspr"), tmp_path / "out")
    assert caspr.kind == "CASPR folder"
    assert (tmp_path / "out" / "robot" / "robot.toml").is_file()
    with pytest.raises(CdrpmError, match=r"no such file or folder, and no library robot \("):
        resolve("no_such_robot", tmp_path)
    with pytest.raises(CdrpmError, match="is a file but not a robot.toml"):
        resolve(str(ACROBOT / "README.md"), tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(CdrpmError, match="neither a robot.toml nor CASPR"):
        resolve(str(tmp_path / "empty"), tmp_path)


def test_a_bad_robot_exits_2_with_one_line_and_writes_nothing(tmp_path: Path) -> None:
    """Through the console script once, the other refusals in this process (the same main)."""
    out = tmp_path / "v"
    proc = script("validate", "no_such_robot", "--check", "pd_circle", "--out", str(out))
    for refused in (proc, in_process("validate", str(ACROBOT / "README.md"), "--out", str(out)),
                    in_process("validate", "../acrobot", "--out", str(out))):  # fmt: skip
        assert refused.returncode == 2, refused.stderr
        assert len(refused.stderr.splitlines()) == 1, refused.stderr
        assert refused.stderr.startswith("cdrpm-bench: ROBOT: ")
    for stiffness in ('"lots"', "[1.0, 2.0]", "-2e4"):  # a robot file's bad [cables] EA
        folder = tmp_path / f"cables {stiffness}"
        folder.mkdir()
        text = (ACROBOT / "robot.toml").read_text() + f"\n[cables]\nstiffness = {stiffness}\n"
        (folder / "robot.toml").write_text(text)
        bad = in_process("validate", str(folder / "robot.toml"), "--check",
                         "elastic_free_vibration", "--out", str(out))  # fmt: skip
        assert bad.returncode == 2, bad.stderr
        assert len(bad.stderr.splitlines()) == 1, bad.stderr
        assert f"{folder / 'robot.toml'}: cables.stiffness: " in bad.stderr
    check = in_process("validate", "acrobot", "--check", "nothing", "--out", str(out))
    assert check.returncode == 2
    assert "--check: invalid choice: 'nothing'" in check.stderr
    jobs = in_process("validate", "acrobot", "--jobs", "0", "--out", str(out))
    assert (jobs.returncode, jobs.stderr) == (2, "cdrpm-bench: --jobs: 0, expected at least 1\n")
    assert not out.exists()


def test_no_home_balance_leaves_the_checks_that_need_it_not_run(tmp_path: Path) -> None:
    """A robot whose cables cannot hold it at home: the workspaces run (and find it holds
    nowhere), every check that starts from the home balance reads not run, with the reason."""
    status, record = validate(str(_weak_acrobot(tmp_path / "weak")), tmp_path / "v", quick=True)
    assert status == 0
    verdicts = {v["check"]: v for v in record["verdicts"]}
    assert set(verdicts) == set(CHECKS)
    for check in NEEDS_BALANCE:
        assert verdicts[check]["status"] == "not run"
        assert (
            "no tensions within the limits hold the platform at home" in verdicts[check]["reason"]
        )
    for check in ("workspace_gravity", "workspace_box"):
        assert verdicts[check]["status"] == "pass"
    summary = json.loads((tmp_path / "v" / "results" / "acrobot.workspace_gravity" /
                          "summary.json").read_text())  # fmt: skip
    assert summary["volume_fraction"]["static"] == [0.0]


def test_a_verdict_reads_its_summary() -> None:
    """The worst engine's position error against its tolerance; a failed summary is a fail;
    workspaces count their disagreements; a check without a summary is not run."""
    summary = {
        "passed": False,
        "comparisons": {
            "mujoco_vs_reference": {"max_position_error_m": 3e-9, "position_tolerance_m": 1e-9},
            "pinocchio_vs_reference": {"max_position_error_m": 1e-12, "position_tolerance_m": 1e-9},
        },
    }
    v = verdict("free_vibration", summary, None)
    assert (v["status"], v["figure"], v["bound"], v["unit"]) == ("fail", 3e-9, 1e-9, "m")
    v = verdict("workspace_box", {"passed": True, "disagreements": 2}, None)
    assert (v["status"], v["figure"], v["bound"], v["unit"]) == ("pass", 2.0, 0.0, "poses")
    v = verdict("pd_circle", None, "why")
    assert (v["status"], v["reason"]) == ("not run", "why")


def test_a_robot_with_pulleys_gets_the_pulley_check_and_the_refused_ones_say_why(
    tmp_path: Path,
) -> None:
    """CAROCA's rotating-pulley cable set: the pulleys' open loop is generated and every engine
    agrees on it (MuJoCo wrapping its own tendons); a closed loop, which the compiled kernels
    cannot run over pulleys, reads not run with the refusal's line."""
    folder = MODELS_ROOT / "caroca" / "with_rotating_pulleys"
    status, record = validate(str(folder), tmp_path / "v", quick=True,
                              checks=["pulleys", "pd_circle"])  # fmt: skip
    assert status == 0
    verdicts = {v["check"]: v for v in record["verdicts"]}
    assert verdicts["pulleys"]["status"] == "pass", verdicts["pulleys"]
    assert verdicts["pulleys"]["figure"] <= verdicts["pulleys"]["bound"]
    refused = verdicts["pd_circle"]
    assert refused["status"] == "not run"
    assert refused["reason"].startswith("the bench cannot run it on this robot: ")
    assert 'robot.pulley_fixed_locations: pulleys with kind = "pd"' in refused["reason"]
