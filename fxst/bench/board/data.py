"""The board's own data: :class:`BoardSection`, a section another part of fxst adds to the
page. The numbers the board draws are the verdict's (:mod:`fxst.bench.verdict.data`); their
dataclasses are importable here too, as they were before the verdict and the board were apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["BoardSection"]


@dataclass(frozen=True)
class BoardSection:
    """A section another part of fxst adds: its title, Markdown body, charts (caption, PNG data
    URI) and the data written under ``sections[key]`` of leaderboard.json."""

    key: str
    title: str
    markdown: str
    figures: tuple[tuple[str, str], ...] = ()
    data: dict[str, Any] = field(default_factory=dict)
