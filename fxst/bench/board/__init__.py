"""The board drawn: its data (:mod:`~fxst.bench.board.data`), the leaderboard in Markdown, HTML
and charts (:mod:`~fxst.bench.board.leaderboard`), JSON (:mod:`~fxst.bench.board.as_json`),
shared table markup (:mod:`~fxst.bench.board.markup`), the ladders' section
(:mod:`~fxst.bench.board.robustness`) and the per-family section
(:mod:`~fxst.bench.board.families`).

This package replaced the module ``fxst.bench.board``: its names are in
:mod:`fxst.bench.board.data`.
"""

from fxst.moved import moved_attribute


def __getattr__(name: str) -> object:
    moved_attribute(__name__, name)
