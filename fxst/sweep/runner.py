"""Run a sweep end to end: plan, open (or resume) the output, run the chunks that are not done
(here, in local processes, or on Dask), commit each as it finishes, then summarise and plot.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from tqdm import tqdm

from fxst.robot import Robot
from fxst.sweep.execute import ChunkTask, check_dask_address, local_layout, run_dask, run_local
from fxst.sweep.report import plot_convergence, summary_table
from fxst.sweep.spec import Plan, SweepSpec, plan
from fxst.sweep.store import SweepDir, read_runs

__all__ = ["SweepOutcome", "run_sweep"]


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did: runs in the spec, already done before, computed now, failed
    (all sessions), the output folder, the plot, and the wall time of this session (s)."""

    n_runs: int
    n_resumed: int
    n_computed: int
    n_failed: int
    out: Path
    plot: Path | None
    wall_time_s: float


def _tasks(p: Plan, chunk_ids: list[int], threads: int) -> list[ChunkTask]:
    spec = p.spec
    every = spec.trajectory_every or None
    return [ChunkTask(c.chunk_id, p.robots[c.robot],
                      tuple(p.runs[i].scenario for i in c.run_ids), threads, every)
            for c in (p.chunks[i] for i in chunk_ids)]


def run_sweep(spec: SweepSpec, out: str | Path, *, workers: int | None = None,
              threads: int | None = None, dask: str | None = None, dask_workers: int = 2,
              progress: bool = True, plot: bool = True, robots: dict[str, Robot] | None = None,
              stream: TextIO | None = None) -> SweepOutcome:
    """Run (or resume) the sweep ``spec`` into the folder ``out``.

    Args:
        workers, threads: local worker processes and OpenMP threads per worker (default:
            :func:`fxst.sweep.execute.local_layout`); ignored with ``dask``.
        dask: ``"local"`` (a ``LocalCluster`` of ``dask_workers`` processes) or a scheduler
            address ``tcp://host:port``; each task then uses ``threads`` (default 1) threads.
        progress: show a progress bar (tqdm, on stderr).
        plot: write ``convergence.png`` at the end.
        stream: where the summary is printed (default ``sys.stdout``).

    Bad input (spec values, an output folder of a different spec) raises ``ValueError`` before
    anything is written.
    """
    t_start = time.perf_counter()
    stream = stream if stream is not None else sys.stdout
    if dask is not None:
        check_dask_address(dask)
    else:
        local_layout(1, workers, threads)  # checks the values before anything is written
    p = plan(spec, robots)
    sdir = SweepDir.open(out, p)
    done = sdir.done_chunks()
    if done and (note := sdir.version_change()):
        print(f"warning: {note}", file=sys.stderr)
    todo = [c.chunk_id for c in p.chunks if c.chunk_id not in done]
    n_resumed = sum(len(p.chunks[i].run_ids) for i in done)
    failed = 0
    if done:
        prev = read_runs(sdir.path)
        failed = int((prev["status"] != "ok").sum())
    bar = tqdm(total=len(p.runs), initial=n_resumed, unit="run", desc="sweep",
               disable=not progress, dynamic_ncols=True, smoothing=0.1,
               bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} runs [{elapsed}<{remaining}, "
                          "{rate_fmt}{postfix}]")
    bar.set_postfix(failed=failed)
    counted = {cid: 0.0 for cid in todo}

    def advance(cid: int, fraction: float) -> None:
        step = fraction * len(p.chunks[cid].run_ids)
        counted[cid] += step
        bar.update(step)

    computed = 0
    try:
        if dask is not None:
            results = run_dask(_tasks(p, todo, threads or 1), dask, dask_workers)
        else:
            n_workers, n_threads = local_layout(len(todo), workers, threads)
            results = run_local(_tasks(p, todo, n_threads), n_workers, advance)
        for cid, result in results:
            chunk = p.chunks[cid]
            sdir.write_chunk(chunk, result)
            computed += len(chunk.run_ids)
            failed += sum(1 for f in result.failure if f)
            bar.update(len(chunk.run_ids) - counted[cid])
            counted[cid] = len(chunk.run_ids)
            bar.n = n_resumed + computed  # exact, whatever the rounding of the partial updates
            bar.set_postfix(failed=failed)
    finally:
        bar.close()
    wall = time.perf_counter() - t_start
    sdir.write_meta(status="complete", last_session={"computed_runs": computed,
                                                      "resumed_runs": n_resumed,
                                                      "wall_time_s": round(wall, 3)})
    df = read_runs(sdir.path)
    print(f"{len(df)} runs ({n_resumed} from before, {computed} now), {failed} failed, "
          f"in {sdir.path}/runs.parquet", file=stream)
    print(summary_table(df), file=stream)
    png = None
    if plot and len(df):
        png = plot_convergence(df, sdir.path / "convergence.png", spec.convergence_tol_rad)
        print(f"wrote {png}", file=stream)
    return SweepOutcome(len(p.runs), n_resumed, computed, failed, sdir.path, png, wall)
