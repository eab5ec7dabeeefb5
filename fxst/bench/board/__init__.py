"""The board drawn: a built :class:`fxst.bench.verdict.data.Board` turned into the leaderboard in
Markdown, HTML and charts (:mod:`~fxst.bench.board.leaderboard`), JSON
(:mod:`~fxst.bench.board.as_json`), with shared table markup (:mod:`~fxst.bench.board.markup`),
the ladders' section (:mod:`~fxst.bench.board.robustness`), the per-family section
(:mod:`~fxst.bench.board.families`) and the sections' data (:mod:`~fxst.bench.board.data`).
Every number it shows is computed by :mod:`fxst.bench.verdict`; the arrows point from the board
to the verdict, never back.

This package replaced the module ``fxst.bench.board``: its names are in
:mod:`fxst.bench.board.data`.
"""

from fxst.moved import moved_attribute


def __getattr__(name: str) -> object:
    moved_attribute(__name__, name)
