"""Initial states of a sweep: a grid, seeded uniform or Latin-hypercube samples in a box, or an
explicit list.

A :class:`StateSet` describes one axis of initial vectors (``x0`` in rad as tangent coordinates
at neutral, or ``v0`` in rad/s); :meth:`StateSet.points` gives them as an ``(M, nv)`` array, the
same for the same description on any machine (seeded ``numpy`` / ``scipy.stats.qmc``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.errors import SamplingError

__all__ = ["SAMPLES", "SamplingError", "StateSet"]

#: The accepted values of ``sample``.
SAMPLES = ("grid", "uniform", "lhs", "list")



def _floats(name: str, value: Any) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in np.atleast_1d(np.asarray(value, dtype=float)).ravel())
    except (TypeError, ValueError):
        raise SamplingError(f"{name}={value!r} is not a list of numbers") from None
    if not vals or not all(math.isfinite(x) for x in vals):
        raise SamplingError(f"{name}={value!r} must be finite numbers")
    return vals


@dataclass(frozen=True)
class StateSet:
    """One axis of initial vectors.

    Attributes:
        name: what the vectors are (``"x0"`` or ``"v0"``), for messages.
        sample: ``"grid"`` (``count`` points per dimension, ends included), ``"uniform"``
            (``count`` i.i.d. points), ``"lhs"`` (a Latin hypercube of ``count`` points),
            ``"list"`` (the vectors of ``values``).
        low, high: the box (one value per joint, ``low ≤ high``), units of the vectors.
        count: number of points (``uniform``, ``lhs``), points per dimension (``grid``; one
            value, or one per dimension).
        seed: seed of ``uniform`` and ``lhs``.
        values: the vectors of ``list``.
    """

    name: str = "x0"
    sample: str = "list"
    low: tuple[float, ...] = ()
    high: tuple[float, ...] = ()
    count: tuple[int, ...] = ()
    seed: int = 0
    values: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self) -> None:
        n = self.name
        if self.sample not in SAMPLES:
            raise SamplingError(f"{n}.sample={self.sample!r} is not one of "
                                f"{', '.join(SAMPLES)}")
        if self.sample == "list":
            if not self.values:
                raise SamplingError(f"{n} is an empty list of initial states")
            sizes = {len(v) for v in self.values}
            if len(sizes) != 1:
                raise SamplingError(f"{n} vectors have different lengths {sorted(sizes)}")
            return
        if not self.low or len(self.low) != len(self.high):
            raise SamplingError(f"{n}.low={list(self.low)} and {n}.high={list(self.high)} "
                                "must be lists of the same length (one value per joint)")
        for i, (lo, hi) in enumerate(zip(self.low, self.high, strict=True)):
            if lo > hi:
                raise SamplingError(f"{n} range {i + 1} has low {lo:g} > high {hi:g}")
        if not self.count or any(c < 1 for c in self.count):
            raise SamplingError(f"{n}.count={list(self.count)} must be integer(s) >= 1")
        if self.sample != "grid" and len(self.count) != 1:
            raise SamplingError(f"{n}.count={list(self.count)}: give one total count for "
                                f"sample={self.sample!r}")
        if self.sample == "grid" and len(self.count) not in (1, len(self.low)):
            raise SamplingError(f"{n}.count={list(self.count)}: give one count per dimension "
                                f"({len(self.low)}) or one for all")

    @property
    def dim(self) -> int:
        """Length of each vector."""
        return len(self.values[0]) if self.sample == "list" else len(self.low)

    def __len__(self) -> int:
        if self.sample == "list":
            return len(self.values)
        if self.sample == "grid":
            counts = self.count * self.dim if len(self.count) == 1 else self.count
            return math.prod(counts)
        return self.count[0]

    def points(self) -> np.ndarray:
        """The vectors, ``(M, dim)``, in a fixed order (grid: last dimension fastest)."""
        if self.sample == "list":
            return np.array(self.values, dtype=float)
        lo, hi = np.array(self.low), np.array(self.high)
        if self.sample == "grid":
            counts = self.count * self.dim if len(self.count) == 1 else self.count
            axes = [np.linspace(a, b, c) for a, b, c in zip(lo, hi, counts, strict=True)]
            return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.dim)
        if self.sample == "uniform":
            return np.random.default_rng(self.seed).uniform(lo, hi, (self.count[0], self.dim))
        from scipy.stats import qmc

        rng = np.random.default_rng(self.seed)
        try:
            unit = qmc.LatinHypercube(d=self.dim, rng=rng)
        except TypeError:  # scipy < 1.15 calls it seed
            unit = qmc.LatinHypercube(d=self.dim, seed=rng)
        return lo + (hi - lo) * unit.random(self.count[0])

    def to_dict(self) -> dict[str, Any]:
        """The canonical JSON-ready form (what ``sweep.json`` holds)."""
        if self.sample == "list":
            return {"sample": "list", "values": [list(v) for v in self.values]}
        return {"sample": self.sample, "low": list(self.low), "high": list(self.high),
                "count": list(self.count), "seed": self.seed}

    @classmethod
    def from_spec(cls, name: str, raw: Any) -> StateSet:
        """From a spec value: a table ``{sample, count, low, high, seed}`` or ``{values}``, one
        vector ``[1.5, 0.2]``, or a list of vectors ``[[1.5, 0.2], [1.0, 0.0]]``."""
        if isinstance(raw, dict):
            known = {"sample", "count", "low", "high", "seed", "values"}
            unknown = sorted(set(raw) - known)
            if unknown:
                raise SamplingError(f"unknown key(s) {', '.join(unknown)} in [{name}]; "
                                    f"accepted: {', '.join(sorted(known))}")
            sample = raw.get("sample", "list" if "values" in raw else None)
            if sample is None:
                raise SamplingError(f"[{name}] needs sample = one of {', '.join(SAMPLES)}")
            if sample == "list":
                return cls.from_spec(name, raw.get("values", []))
            if not isinstance(sample, str) or sample not in SAMPLES:
                raise SamplingError(f"{name}.sample={sample!r} is not one of "
                                    f"{', '.join(SAMPLES)}")
            for key in ("low", "high", "count"):
                if key not in raw:
                    raise SamplingError(f"[{name}] with sample = {sample!r} needs {key}")
            count = raw["count"]
            counts = count if isinstance(count, list) else [count]
            if not counts or not all(isinstance(c, int) and not isinstance(c, bool)
                                     for c in counts):
                raise SamplingError(f"{name}.count={count!r} must be integer(s) >= 1")
            seed = raw.get("seed", 0)
            if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
                raise SamplingError(f"{name}.seed={seed!r} must be an integer >= 0")
            return cls(name, sample, _floats(f"{name}.low", raw["low"]),
                       _floats(f"{name}.high", raw["high"]), tuple(counts), seed)
        if isinstance(raw, list | tuple):
            if not raw:
                raise SamplingError(f"{name} is an empty list of initial states")
            if all(isinstance(x, list | tuple) for x in raw):
                return cls(name, "list", values=tuple(_floats(name, x) for x in raw))
            return cls(name, "list", values=(_floats(name, raw),))
        raise SamplingError(f"{name}={raw!r} is not a vector, a list of vectors or a table "
                            "with sample = grid/uniform/lhs")
