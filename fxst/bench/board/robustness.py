"""Robustness profiles from a bench's ladder rows: per robot, ladder, controller and rung the
success rate and the IQM cost of the successful runs, with 95 % CIs; per ladder the robustness
score; one small-multiples figure per robot.

Pure functions of the rows DataFrame (``runs.parquet``, rows with ``kind_of_task == "ladder"``
and the columns ``ladder``, ``rung``, ``rung_index``; see :mod:`fxst.bench.tasks.ladders`):

- success: ``status == "ok"`` (a failed run of any kind, ``not_converged`` included, is not a
  success); rows of ``failure_kind == "infrastructure"`` are left out of every statistic and
  counted separately.
- success rate ``k / n`` with the 95 % Wilson score interval; the IQM (mean of the middle half)
  of ``cost`` over the successful runs with a 95 % percentile bootstrap CI (seeded; none below
  2 successful runs).
- fraction passed: the number of rungs, consecutive from the mildest, whose success rate is
  ≥ ``pass_rate``, over the ladder's rungs (a rung passed after a failed one does not count:
  success that is not monotone in severity counts up to the first failed rung only).
- AUC: the area under the success-rate step curve over the rung index, normalised to [0, 1]
  (the mean success rate over the rungs).

A controller is its ``controller`` label, with `` (tuned)`` for rows of ``track == "tuned"``
and `` [source]`` when the rows come from several folders (``source``).
"""

from __future__ import annotations

import base64
import io
import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.bench.board.data import Board, BoardSection
from fxst.bench.board.markup import md_table
from fxst.bench.tasks.ladders import DEFAULT_PASS_RATE, UNITS
from fxst.bench.verdict.scores import iqm

__all__ = ["RungStats", "LadderScore", "ladder_rows", "wilson_interval",
           "rung_stats", "ladder_scores", "robustness_json", "robustness_figure",
           "robustness_section", "leaderboard_section", "suite_pass_rate"]

#: the z of a two-sided 95 % interval
Z95 = 1.959963984540054


@dataclass(frozen=True)
class RungStats:
    """One controller on one rung: runs ``n`` (infrastructure rows left out), successes
    ``n_ok``, success rate with its 95 % Wilson CI, IQM cost of the successful runs with its
    95 % bootstrap CI (NaN without successful runs; CI NaN below 2)."""

    robot: str
    ladder: str
    controller: str
    rung: float
    rung_index: int
    n: int
    n_ok: int
    success: float
    success_low: float
    success_high: float
    iqm_cost: float
    cost_low: float
    cost_high: float


@dataclass(frozen=True)
class LadderScore:
    """One controller on one ladder: rungs, the fraction passed, the AUC of the success curve,
    and the first rung not passed (its value; NaN when every rung is passed)."""

    robot: str
    ladder: str
    controller: str
    n_rungs: int
    fraction_passed: float
    auc: float
    first_failed_rung: float


def ladder_rows(df: Any) -> Any:
    """The ladder rows of ``df`` (a pandas DataFrame), a ``who`` column added (the controller
    as shown), infrastructure rows removed; an empty frame when there are none."""
    if not len(df) or "ladder" not in df.columns:
        return df.iloc[0:0].assign(who=[])
    if "kind_of_task" in df.columns:
        lad = df[df["kind_of_task"] == "ladder"]
    else:
        lad = df[df["ladder"].notna()]
    if "failure_kind" in lad.columns:
        lad = lad[lad["failure_kind"] != "infrastructure"]
    who = lad["controller"].astype(str)
    if "track" in lad.columns:
        who = who + np.where(lad["track"] == "tuned", " (tuned)", "")
    if "source" in lad.columns and lad["source"].nunique() > 1:
        who = who + " [" + lad["source"].astype(str) + "]"
    return lad.assign(who=who)


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials (NaN, NaN for ``n = 0``)."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo, hi = max(0.0, mid - half), min(1.0, mid + half)
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)  # exact at the edges


def _bootstrap_iqm(cost: np.ndarray, resamples: int, key: str, seed: int
                   ) -> tuple[float, float]:
    if len(cost) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng([seed, zlib.crc32(key.encode())])
    idx = rng.integers(0, len(cost), (resamples, len(cost)))
    boot = iqm(cost[idx], axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(lo), float(hi)


def rung_stats(df: Any, *, resamples: int = 1000, seed: int = 0) -> tuple[RungStats, ...]:
    """Every (robot, ladder, controller, rung) of the ladder rows of ``df``, sorted by robot,
    ladder, controller and rung index."""
    lad = ladder_rows(df)
    out = []
    for (robot, ladder, who, idx), g in lad.groupby(["robot", "ladder", "who", "rung_index"],
                                                    sort=True):
        ok = (g["status"] == "ok").to_numpy()
        n, k = len(g), int(ok.sum())
        lo, hi = wilson_interval(k, n)
        cost = g["cost"].to_numpy(float)[ok]
        cost = cost[np.isfinite(cost)]
        key = f"{robot}/{ladder}/{who}/{idx}"
        clo, chi = _bootstrap_iqm(cost, resamples, key, seed)
        out.append(RungStats(str(robot), str(ladder), str(who), float(g["rung"].iloc[0]),
                             int(idx), n, k, k / n, lo, hi,
                             float(iqm(cost)) if len(cost) else math.nan,
                             clo, chi))
    return tuple(out)


def ladder_scores(stats: tuple[RungStats, ...], pass_rate: float = DEFAULT_PASS_RATE
                  ) -> tuple[LadderScore, ...]:
    """The robustness score of each (robot, ladder, controller) from its rungs' stats (see the
    module docstring: fraction passed, AUC)."""
    groups: dict[tuple[str, str, str], list[RungStats]] = {}
    for s in stats:
        groups.setdefault((s.robot, s.ladder, s.controller), []).append(s)
    out = []
    for (robot, ladder, who), rungs in groups.items():
        rungs = sorted(rungs, key=lambda s: s.rung_index)
        passed, first_failed = 0, math.nan
        for s in rungs:
            if s.success >= pass_rate:
                passed += 1
            else:
                first_failed = s.rung
                break
        out.append(LadderScore(robot, ladder, who, len(rungs), passed / len(rungs),
                               float(np.mean([s.success for s in rungs])), first_failed))
    return tuple(out)


def _unit(ladder: str) -> str:
    if ladder in UNITS:
        return UNITS[ladder]
    if ladder.startswith("mass_j"):
        return UNITS["link_mass"]
    return ""


def _num(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def robustness_json(df: Any, *, pass_rate: float = DEFAULT_PASS_RATE, resamples: int = 1000,
                    seed: int = 0) -> dict[str, Any]:
    """The numbers for ``leaderboard.json``: ``{"pass_rate", "definitions",
    "n_infrastructure", "robots": {robot: {ladder: {"unit", "rungs": [...], "controllers":
    {controller: {"fraction_passed", "auc", "first_failed_rung", "per_rung": [{"rung",
    "rung_index", "n", "n_ok", "success", "success_ci", "iqm_cost", "iqm_cost_ci"}]}}}}}}``
    (NaN written as null)."""
    stats = rung_stats(df, resamples=resamples, seed=seed)
    scores = {(s.robot, s.ladder, s.controller): s for s in ladder_scores(stats, pass_rate)}
    n_infra = 0
    if len(df) and "failure_kind" in df.columns and "ladder" in df.columns:
        lad = df[df["kind_of_task"] == "ladder"] if "kind_of_task" in df.columns else \
            df[df["ladder"].notna()]
        n_infra = int((lad["failure_kind"] == "infrastructure").sum())
    robots: dict[str, Any] = {}
    for s in stats:
        lad_d = robots.setdefault(s.robot, {}).setdefault(
            s.ladder, {"unit": _unit(s.ladder), "rungs": [], "controllers": {}})
        if s.rung not in lad_d["rungs"]:
            lad_d["rungs"].append(s.rung)
        sc = scores[s.robot, s.ladder, s.controller]
        c = lad_d["controllers"].setdefault(s.controller, {
            "fraction_passed": sc.fraction_passed, "auc": sc.auc,
            "first_failed_rung": _num(sc.first_failed_rung), "per_rung": []})
        c["per_rung"].append({
            "rung": s.rung, "rung_index": s.rung_index, "n": s.n, "n_ok": s.n_ok,
            "success": s.success, "success_ci": [_num(s.success_low), _num(s.success_high)],
            "iqm_cost": _num(s.iqm_cost), "iqm_cost_ci": [_num(s.cost_low), _num(s.cost_high)]})
    for lads in robots.values():
        for lad_d in lads.values():
            lad_d["rungs"].sort(key=lambda r: next(
                p["rung_index"] for c in lad_d["controllers"].values() for p in c["per_rung"]
                if p["rung"] == r))
    return {"pass_rate": pass_rate, "n_infrastructure": n_infra, "definitions": {
        "success": "status ok (not failed, not_converged included in failed)",
        "success_ci": "95 % Wilson score interval",
        "iqm_cost": "interquartile mean of cost over the successful runs; CI: 95 % "
                    f"percentile bootstrap, {resamples} resamples",
        "fraction_passed": f"rungs with success >= {pass_rate:g}, consecutive from the "
                           "mildest, over the ladder's rungs",
        "auc": "mean success rate over the rungs (area under the step curve over the rung "
               "index, normalised to [0, 1])"}, "robots": robots}


def robustness_figure(df: Any, robot: str, *, pass_rate: float = DEFAULT_PASS_RATE) -> bytes:
    """A PNG: a panel per ladder of ``robot`` (success rate against rung, mildest left), a line
    per controller (each shifted by a multiple of 0.02 so that equal lines show), the pass rate
    dashed. Empty bytes when the robot has no ladder rows."""
    stats = [s for s in rung_stats(df, resamples=1) if s.robot == robot]
    if not stats:
        return b""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ladders = list(dict.fromkeys(s.ladder for s in stats))
    whos = list(dict.fromkeys(s.controller for s in sorted(stats, key=lambda s: s.controller)))
    ncol = min(4, len(ladders))
    nrow = math.ceil(len(ladders) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.5 * nrow), squeeze=False,
                             sharey=True)
    colors = [plt.get_cmap("tab10")(i) for i in range(10)]
    for ax, ladder in zip(axes.flat, ladders, strict=False):
        mine = [s for s in stats if s.ladder == ladder]
        rungs = sorted({(s.rung_index, s.rung) for s in mine})
        for i, who in enumerate(whos):
            pts = sorted((s.rung_index, s.success) for s in mine if s.controller == who)
            if pts:
                x, y = zip(*pts, strict=True)
                dy = 0.02 * (i - (len(whos) - 1) / 2)  # equal curves side by side, not hidden
                ax.plot(x, np.array(y) + dy, marker="o", ms=3, label=who, color=colors[i % 10],
                        ls=("-", "--", ":")[(i // 10) % 3])
        ax.axhline(pass_rate, color="grey", lw=0.8, ls="--")
        ax.set_xticks([r[0] for r in rungs], [f"{r[1]:g}" for r in rungs], fontsize=7)
        ax.set_title(ladder, fontsize=9)
        ax.set_xlabel(_unit(ladder), fontsize=7)
        ax.set_ylim(-0.1, 1.1)
    for ax in list(axes.flat)[len(ladders):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("success rate", fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=7,
               bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(f"{robot}: robustness ladders (success rate per rung; lines offset by "
                 "0.02 so that equal ones show)", fontsize=10)
    fig.tight_layout(rect=(0, 0.3 / (2.5 * nrow), 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def robustness_section(df: Any, *, pass_rate: float = DEFAULT_PASS_RATE,
                       resamples: int = 1000, seed: int = 0) -> BoardSection | None:
    """The leaderboard's "Robustness ladders" section: its Markdown, one PNG per robot and the
    numbers (:func:`robustness_json`); None when ``df`` has no ladder rows."""
    data = robustness_json(df, pass_rate=pass_rate, resamples=resamples, seed=seed)
    if not data["robots"]:
        return None
    intro = (f"Each ladder steps one perturbation through severities (the mildest first); a "
             f"rung is passed when ≥ {100 * pass_rate:g} % of its runs succeed (status ok). "
             "Score: the fraction of the ladder passed (consecutive rungs from the mildest) "
             "and the AUC (the mean success rate over the rungs). Success rates with 95 % "
             "Wilson CIs; IQM cost of the successful runs with 95 % bootstrap CIs in "
             "leaderboard.json.")
    md = [intro, ""]
    if data["n_infrastructure"]:
        md += [f"{data['n_infrastructure']} ladder runs could not be computed "
               "(infrastructure)", ""]
    figures = []
    for robot, lads in data["robots"].items():
        whos = sorted({w for lad in lads.values() for w in lad["controllers"]})
        head = ["ladder", "unit", "rungs"] + whos
        rows = []
        for name, lad in lads.items():
            cells = []
            for w in whos:
                c = lad["controllers"].get(w)
                cells.append("—" if c is None else
                             f"{_fmt(c['fraction_passed'])} (AUC {_fmt(c['auc'])})")
            rows.append([name, lad["unit"], ", ".join(f"{r:g}" for r in lad["rungs"])] + cells)
        rung_head = ["ladder", "rung"] + whos
        rung_rows = []
        for name, lad in lads.items():
            index_of = {p["rung"]: p["rung_index"] for c in lad["controllers"].values()
                        for p in c["per_rung"]}  # a rung's cells by its rung_index
            for r in lad["rungs"]:
                cells = []
                for w in whos:
                    c = lad["controllers"].get(w)
                    p = next((p for p in c["per_rung"] if p["rung_index"] == index_of[r]),
                             None) if c else None
                    cells.append("—" if p is None else
                                 f"{p['n_ok']}/{p['n']} [{_fmt(p['success_ci'][0])}, "
                                 f"{_fmt(p['success_ci'][1])}]")
                rung_rows.append([name, f"{r:g}"] + cells)
        md += [f"### {robot}: fraction passed (AUC)", "", md_table(head, rows), "",
               "Success per rung (successes/runs [95 % CI]):", "",
               md_table(rung_head, rung_rows), ""]
        png = robustness_figure(df, robot, pass_rate=pass_rate)
        if png:
            figures.append((f"{robot}: success rate per rung",
                            "data:image/png;base64," + base64.b64encode(png).decode("ascii")))
    return BoardSection("robustness", "Robustness ladders", "\n".join(md), tuple(figures), data)


def leaderboard_section(board: Board, rows: Any) -> BoardSection | None:
    """The section provider of :data:`fxst.bench.board.leaderboard.SECTION_PROVIDERS`: the ladders
    of ``rows`` at the pass rate of the board's suite, read with the seed the rows were drawn
    with (``--seed``: the hash covers it); the default pass rate only when the suite file is not
    at hand or no longer the one the rows come from."""
    return robustness_section(rows, pass_rate=suite_pass_rate(board, rows))


def suite_pass_rate(board: Board, rows: Any) -> float:
    """The ``pass_rate`` of the suite ``board`` was computed on (its file and hash), whatever
    seed its rows were drawn with (their ``seed`` column); :data:`DEFAULT_PASS_RATE` when that
    suite cannot be read again."""
    from fxst.bench.tasks.suite import suite_of

    seeds: list[int] = []
    if len(rows) and "seed" in rows.columns:
        seeds = sorted({int(s) for s in rows["seed"].dropna()})
    st = suite_of(board.suite_source or None, board.suite_hash, seeds)
    if st is None or st.ladders is None:
        return DEFAULT_PASS_RATE
    return st.ladders.pass_rate
