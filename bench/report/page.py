"""The page's pieces: a :class:`Section` of blocks, and the :class:`Pictures` MuJoCo draws.

:class:`Report` is what every section builder reads and adds to: the inputs, the pictures
queued for drawing and the list of pieces the results lack.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import bench.report.figures as fg
from bench.report.load import Inputs, ScenarioResults
from bench.report.render import RenderError, View, render


def _blocks() -> list[dict[str, Any]]:
    """An empty block list (a typed default factory)."""
    return []


@dataclass
class Section:
    """A section of the page: a title and a list of blocks (claim, text, figure, table...)."""

    title: str
    anchor: str
    blocks: list[dict[str, Any]] = field(default_factory=_blocks)
    id: str = ""
    description: str = ""
    verdict: str = ""
    verdict_class: str = ""
    newpage: bool = False

    def claim(self, paper: str, ours: str) -> None:
        """The paper's claim in one sentence, and what our results say."""
        block = {"kind": "claim", "paper": paper[0].upper() + paper[1:], "ours": ours}
        self.blocks.insert(0, block)

    def text(self, text: str) -> None:
        """A paragraph."""
        self.blocks.append({"kind": "text", "text": text})

    def missing(self, text: str) -> None:
        """A note on what the results lack."""
        self.blocks.append({"kind": "missing", "text": text})

    def heading(self, text: str) -> None:
        """A sub-heading."""
        self.blocks.append({"kind": "heading", "text": text})

    def figure(self, uri: fg.Uri, alt: str, caption: str) -> None:
        """A figure (an SVG or PNG data URI, or the future of one: :func:`fg.deferred`)."""
        self.blocks.append({"kind": "figure", "uri": uri, "alt": alt, "caption": caption})

    def table(self, t: dict[str, Any]) -> None:
        """A table."""
        if t["rows"]:
            self.blocks.append({"kind": "table", "table": t})

    def gallery(self, items: list[dict[str, Any]], caption: str) -> None:
        """Pictures side by side."""
        self.blocks.append({"kind": "gallery", "pictures": items, "caption": caption})


class Pictures:
    """Views to draw with MuJoCo, batched per model into one child process."""

    def __init__(self) -> None:
        self._jobs: dict[tuple[str, str, str], list[tuple[View, dict[str, Any]]]] = {}
        self.failure: str | None = None

    def add(self, model: tuple[str, str, str], view: View, item: dict[str, Any]) -> None:
        """Queue a view; ``item['uri']`` is filled in by :meth:`draw`."""
        item.update(width=view.width, height=view.height, uri="")
        self._jobs.setdefault(model, []).append((view, item))

    def queued(self) -> list[tuple[tuple[str, str, str], View, dict[str, Any]]]:
        """Every queued view as ``(model, view, item)``: to carry a worker's queue back."""
        return [(model, view, item) for model, jobs in self._jobs.items() for view, item in jobs]

    def take(self, queued: list[tuple[tuple[str, str, str], View, dict[str, Any]]]) -> None:
        """Queue views another :class:`Pictures` queued (:meth:`queued`), items as they are
        (the same objects as in the sections that show them)."""
        for model, view, item in queued:
            self._jobs.setdefault(model, []).append((view, item))

    def draw(self) -> None:
        """Draw every queued view, one child process per model, the children at once; on
        failure, leave the URIs empty and keep the reason."""
        from concurrent.futures import ThreadPoolExecutor

        def one(model: tuple[str, str, str]) -> None:
            jobs = self._jobs[model]
            try:
                pngs = render(*model, [view for view, _ in jobs])
            except (RenderError, OSError) as exc:
                self.failure = str(exc)
                return
            for (_, item), png in zip(jobs, pngs, strict=True):
                item["uri"] = fg.png_uri(fg.small_png(png))

        if self._jobs:
            with ThreadPoolExecutor(len(self._jobs)) as pool:  # threads wait on children
                list(pool.map(one, list(self._jobs)))


class Report:
    """What the section builders share while the page is assembled.

    Attributes:
        inputs: The stored results the page is built from.
        pictures: Views queued for MuJoCo, drawn once every section is built.
        absent: The pieces the results lack, named in the page's header.
    """

    def __init__(self, inputs: Inputs) -> None:
        self.inputs = inputs
        self.pictures = Pictures()
        self.absent: list[str] = []

    def all_results(self) -> list[ScenarioResults]:
        """Scenario results, then tolerance studies, workspace analyses and cable-effect
        studies: every summary the report read."""
        inputs = self.inputs
        return (
            inputs.scenarios
            + inputs.tolerance
            + inputs.workspace
            + inputs.cable_effects
            + inputs.calibration
            + inputs.pulleys
        )
