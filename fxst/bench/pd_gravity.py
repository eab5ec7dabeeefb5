"""The bench's 0-point reference controller under the path suites and stored rows name it by
(``fxst.bench.pd_gravity:PDGravity``): a re-export of :mod:`fxst.controllers.pd_gravity`, where
the registered built-in ``pd_gravity`` lives (its equations, defaults and ranges)."""

from fxst.controllers.pd_gravity import SPEC, PDGravity, PDGravityParams

__all__ = ["PDGravity", "PDGravityParams", "SPEC"]
