"""Named presets: a registered controller under another name, with other default options.

A preset is a subclass of its base controller that changes nothing but ``name`` and the defaults
of ``Params`` — the law is the base's, never a copy. ``--gain`` still overrides any option of a
preset (``fixtc_no_observer --gain observer=true`` is plain ``fixtc``).

The FixTC ablations of the reproduction (options of (22), see :mod:`fxst.controllers.fixtc`):

| preset | options | what it removes |
|---|---|---|
| ``fixtc_no_observer`` | ``observer=false`` | the I&I observer (15)–(21): ``η̂ ≡ 0`` |
| ``fixtc_st`` | ``reaching=super_twisting`` | the generalized f1, f2 of Lemma 1: ``f1 = sig^½``, ``f2 = ½ sign`` |
| ``fixtc_linear_st`` | ``surface=linear``, ``reaching=super_twisting`` | the fixed-time surface (13) too: ``S = ė + ke1 e`` |
| ``fixtc_sign`` | ``reaching=sign`` | super-twisting: ``−ks1 sign(S)``, no χ (first-order SMC) |
"""  # noqa: E501

from __future__ import annotations

import dataclasses
from typing import Any

from fxst.controllers.base import ControllerBase, ControllerError, register, set_params
from fxst.controllers.fixtc import FixTC

__all__ = ["preset", "PRESETS"]


def preset(name: str, base: type[ControllerBase], summary: str, **options: Any
           ) -> type[ControllerBase]:
    """Register ``name`` as ``base`` with ``options`` as its default gains/options.

    Args:
        name: the registry name of the preset.
        base: a registered controller class with a frozen ``Params`` dataclass.
        summary: one line for ``fxst controllers`` (the class docstring's first line).
        options: field values of ``base.Params`` (checked as ``--gain`` values are).
    Returns:
        The registered subclass (its ``Params`` a subclass of ``base.Params``).
    """
    if not options:
        raise ControllerError(f"preset {name!r} of {base.name!r} sets no option")
    defaults = set_params(base.Params(), options)  # validates names and values
    fields = [(f.name, f.type, dataclasses.field(default=getattr(defaults, f.name),
                                                 metadata=f.metadata))
              for f in dataclasses.fields(base.Params)]
    rest = name[len(base.name) + 1:] if name.startswith(base.name + "_") else name
    title = base.__name__ + "".join(part.capitalize() for part in rest.split("_"))
    params_cls = dataclasses.make_dataclass(
        f"{title}Params", fields, bases=(base.Params,), frozen=True,
        namespace={"__doc__": f"{base.Params.__name__} with defaults {options}.",
                   "__module__": __name__})
    text = ", ".join(f"{k}={v}" for k, v in options.items())
    cls = type(title, (base,), {
        "__doc__": f"{summary}\n\nPreset of ``{base.name}`` with {text}; same law.",
        "__module__": __name__,
        "name": name,
        "Params": params_cls,
        "preset_of": base.name,
        "preset_options": dict(options),
    })
    # module attributes, so that instances pickle (e.g. to sweep workers)
    globals()[title] = cls
    globals()[params_cls.__name__] = params_cls
    return register(cls)


PRESETS: dict[str, type[ControllerBase]] = {c.name: c for c in (
    preset("fixtc_no_observer", FixTC, "FixTC without the I&I observer (η̂ ≡ 0).",
           observer=False),
    preset("fixtc_st", FixTC, "FixTC with conventional super-twisting (f1 = sig^½, "
           "f2 = ½ sign).", reaching="super_twisting"),
    preset("fixtc_linear_st", FixTC, "Conventional super-twisting on FixTC's linear surface "
           "S = ė + ke1 e, with the observer.", surface="linear", reaching="super_twisting"),
    preset("fixtc_sign", FixTC, "FixTC with a first-order reaching law −ks1 sign(S) (no χ).",
           reaching="sign"),
)}
