"""Run a sweep end to end: plan, check the output folder, connect to Dask (if asked), open (or
resume) the output under its lock, run the chunks that are not done (here, in local processes,
or on Dask), commit each as it finishes, then summarise and plot.

Everything that can be refused is refused before the first file is written: the spec and its
size, the options, the folder (a file, a foreign or other sweep's folder, not writable), the
Dask scheduler (unreachable, or ``distributed`` not installed), the folder's lock (another sweep
holds it).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from fxst.robots.robot import Robot
from fxst.sweep.execute import (
    ChunkTask,
    DaskConnection,
    check_dask_address,
    connect_dask,
    local_layout,
    run_dask,
    run_local,
)
from fxst.sweep.options import SweepOptions
from fxst.sweep.report import failure_note, plot_convergence, summary_table
from fxst.sweep.spec import MAX_RUNS, Plan, SweepSpec, plan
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

    @property
    def ok(self) -> bool:
        """True when every run of the sweep is ok."""
        return self.n_failed == 0


def _tasks(p: Plan, chunk_ids: list[int], threads: int | None,
           run_timeout_s: float | None) -> list[ChunkTask]:
    spec = p.spec
    every = spec.trajectory_every or None
    return [ChunkTask(c.chunk_id, p.robots[c.robot],
                      tuple(p.runs[i].scenario for i in c.run_ids), threads, every,
                      run_timeout_s)
            for c in (p.chunks[i] for i in chunk_ids)]


def run_sweep(spec: SweepSpec, out: str | Path, options: SweepOptions | None = None, *,
              robots: dict[str, Robot] | None = None, stream: TextIO | None = None,
              max_runs: int = MAX_RUNS) -> SweepOutcome:
    """Run (or resume) the sweep ``spec`` into the folder ``out``.

    Args:
        options: how it is run (:class:`fxst.sweep.options.SweepOptions`: local workers and
            threads or Dask, progress bar, plot, run time limit; None: the defaults).
        robots: robots already loaded, by the names of ``spec.robot`` (the others are loaded).
        stream: where the summary is printed (default ``sys.stdout``).
        max_runs: refuse a spec with more runs (counted before anything is expanded).

    Bad input (spec values, an output folder of a different spec or not writable, another
    sweep holding the folder, an unreachable scheduler) raises a
    :class:`fxst.errors.FxstError` before anything is written; a write that fails later
    (a full disk) an :class:`fxst.errors.OutDirError` naming the file, the chunks written
    before kept. Failed runs do not raise: see :attr:`SweepOutcome.n_failed`.
    """
    t_start = time.perf_counter()
    opts = options if options is not None else SweepOptions()
    stream = stream if stream is not None else sys.stdout
    if opts.dask is not None:
        check_dask_address(opts.dask)
    else:
        local_layout(1, opts.workers, opts.threads)  # checks the values before any write
    p = plan(spec, robots, max_runs=max_runs)
    SweepDir.check(out, p)
    conn: DaskConnection | None = connect_dask(opts.dask, opts.dask_workers,
                                               timeout_s=opts.dask_timeout_s) \
        if opts.dask is not None else None
    try:
        sdir = SweepDir.open(out, p)
    except BaseException:
        if conn is not None:
            conn.close()
        raise
    try:
        return _run(p, sdir, conn, t_start, stream, opts)
    finally:
        sdir.close()
        if conn is not None:
            conn.close()


def _run(p: Plan, sdir: SweepDir, conn: DaskConnection | None, t_start: float,
         stream: TextIO, opts: SweepOptions) -> SweepOutcome:
    """The sweep once its folder is open (and locked)."""
    from tqdm import tqdm  # not at import: ``import fxst.sweep`` stays light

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
               disable=not opts.progress, dynamic_ncols=True, smoothing=0.1,
               bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} runs [{elapsed}<{remaining}, "
                          "{rate_fmt}{postfix}]")
    bar.set_postfix(failed=failed)
    # runs of each chunk reported done (less when a worker died and its progress was lost),
    # and the most shown: the bar never goes back (a rerun or a bisection of a chunk whose
    # process died reports its runs again from 0; they are shown once they pass that mark)
    reported = {cid: 0.0 for cid in todo}
    counted = {cid: 0.0 for cid in todo}

    def advance(cid: int, fraction: float) -> None:
        reported[cid] += fraction * len(p.chunks[cid].run_ids)
        if (step := reported[cid] - counted[cid]) > 0:
            counted[cid] = reported[cid]
            bar.update(step)

    def event(message: str) -> None:
        tqdm.write(f"fxst sweep: {message}", file=sys.stderr)

    computed = 0
    try:
        if conn is not None:
            results = run_dask(_tasks(p, todo, opts.threads or 1, opts.run_timeout_s),
                               conn.address, connection=conn)
        else:
            n_workers, n_threads = local_layout(len(todo), opts.workers, opts.threads)
            results = run_local(_tasks(p, todo, n_threads, opts.run_timeout_s), n_workers,
                                advance, on_event=event)
        for cid, result in results:
            chunk = p.chunks[cid]
            sdir.write_chunk(chunk, result)
            computed += len(chunk.run_ids)
            failed += sum(1 for f in result.failure if f)
            bar.update(max(0.0, len(chunk.run_ids) - counted[cid]))
            counted[cid] = reported[cid] = len(chunk.run_ids)
            # exact, whatever the rounding of the partial updates; the other chunks' progress
            # kept (set to the runs written alone, it dropped their progress: the bar went back)
            bar.n = n_resumed + sum(counted.values())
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
    if note := failure_note(df):
        print(note, file=stream)
    png = None
    if opts.plot and len(df):
        png = plot_convergence(df, sdir.path / "convergence.png", p.spec.convergence_tol_rad)
        print(f"wrote {png}", file=stream)
    return SweepOutcome(len(p.runs), n_resumed, computed, failed, sdir.path, png, wall)
