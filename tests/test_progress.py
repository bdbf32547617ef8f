"""The runners' progress bars and cluster connection (:mod:`bench.cases.progress`): a bar is drawn
on a terminal only, from the count already done, and cleared when it closes; without a
scheduler nothing connects and the units run in this process."""

from __future__ import annotations

import io
import sys

import pytest

from bench.cases.progress import cluster_client, progress_bar
from bench.cases.sweep import executor_for, local_executor


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal and keeps what is written."""

    def isatty(self) -> bool:
        return True


def test_a_bar_is_drawn_on_a_terminal_from_the_count_done(monkeypatch: pytest.MonkeyPatch) -> None:
    screen = _Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    with progress_bar(20, "workspace LP", "pose", initial=5) as bar:
        bar.update(3)
        bar.refresh()
        drawn = screen.getvalue()
    assert "workspace LP" in drawn
    assert "8/20" in drawn
    assert "pose" in drawn
    assert screen.getvalue().endswith("\r")  # leave=False: the line is cleared on close


def test_a_bar_keeps_its_line_format(monkeypatch: pytest.MonkeyPatch) -> None:
    screen = _Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    with progress_bar(2.5, "six reference", "s", bar_format="{desc}: {n:.2f}/{total:.2f} s") as bar:
        bar.update(1.25)
        bar.refresh()
    assert "six reference: 1.25/2.50 s" in screen.getvalue()


def test_no_bar_when_stderr_is_not_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    log = io.StringIO()
    monkeypatch.setattr(sys, "stderr", log)
    with progress_bar(10, "scenarios", "scenario") as bar:
        bar.update(10)
    assert bar.disable
    assert log.getvalue() == ""


def test_without_a_scheduler_nothing_connects() -> None:
    with cluster_client(None) as client:
        assert client is None
    with executor_for(None) as executor:
        assert executor is local_executor
