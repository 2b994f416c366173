"""What each idealisation of the loop is worth: the front with one put back at a time.

The real loop of a design (its ``[loop]`` delay, the integrated-accelerometer velocity,
the damping rule with the extra delay) against the same design with one idealisation
restored:

- ``ideal velocity``: q̇1 measured ideally (the state itself) instead of the integrated
  accelerometer with its high-pass;
- ``no delay``: the command acts at the instant of sampling (``[loop] delay = 0``);
- ``abscissa margin``: the former stability rule alone (every mode's equivalent real
  part ≤ −0.3 1/s, no damping rule, no extra delay).

Each front is traced by the same ε-constraint NLP and re-evaluated on its own variant's
exact model; the softest point of each is then evaluated in the real loop too (what the
idealised design does in the loop it will run in). ``workbench pareto DESIGN --system S
--idealisations`` writes them as
``idealisations_<system>.json``, ``.csv`` and ``.png``, and the run's report shows them
when they were traced from the same design.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd

from workbench import plots
from workbench.controller import VelocitySensor
from workbench.errors import InputError
from workbench.jsonsafe import json_text
from workbench.outputs import save_figure, versions, write_csv, write_text
from workbench.pareto import Front
from workbench.sensors import SensorSpec
from workbench.studies import Design, LoopSpec

__all__ = [
    "VARIANTS",
    "ABSCISSA_MARGIN",
    "variant",
    "trace_variants",
    "write_variants",
    "stored_variants",
]

log = logging.getLogger("workbench")

#: The variants, in the order of the report: the real loop first.
VARIANTS = ("real loop", "ideal velocity", "no delay", "abscissa margin")
#: The former abscissa rule, 1/s (the shipped designs' ``margin`` before the damping rule).
ABSCISSA_MARGIN = 0.3


def variant(design: Design, system: str, name: str) -> Design:
    """The design with one idealisation of ``system``'s loop put back.

    Parameters
    ----------
    design
        The design (its real loop).
    system
        ``"semi-active"``, ``"active"`` or ``"ideal"``.
    name
        One of :data:`VARIANTS`.
    """
    if name not in VARIANTS:
        raise InputError(f"idealisation {name!r}; expected one of {list(VARIANTS)}")
    spec = design.system(system)
    if name == "real loop":
        return design
    if name == "ideal velocity":  # no accelerometer left: its noise and filter go with it
        chain = replace(spec.sensor, velocity=VelocitySensor("ideal"), accelerometer=SensorSpec())
        spec = replace(spec, sensor=chain)
        return replace(design, systems={**design.systems, system: spec})
    if name == "no delay":
        loop = design.loop or LoopSpec(design.timing)
        return replace(design, loop=replace(loop, timing=design.timing.with_delay(0.0)))
    settings = replace(spec.settings, min_damping=0.0, extra_delay=0.0, margin=ABSCISSA_MARGIN)
    return replace(design, systems={**design.systems, system: replace(spec, settings=settings)})


def trace_variants(
    design: Design,
    system: str,
    progress: Callable[[str], None] | None = None,
    skip: tuple[str, ...] = (),
    **overrides: Any,
) -> dict[str, Front]:
    """The front of every variant (:data:`VARIANTS`), by name.

    Parameters
    ----------
    design
        The design.
    system
        The controlled system.
    progress
        Progress lines (stderr in the CLI).
    skip
        Variants not to trace (e.g. the real loop, traced already).
    **overrides
        Pareto settings for every variant (``points``, ``starts``, …).
    """
    progress = progress or log.info
    passive = design.simulate("passive").summary(design.suspension.travel_kind)
    passive = {k: passive[k] for k in ("tfe", "travel", "travel_rms")}
    out = {}
    for name in VARIANTS:
        if name in skip:
            continue
        progress(f"{design.name}: {system} front, {name}")
        problem = variant(design, system, name).pareto_problem(
            system, progress=progress, **overrides
        )
        out[name] = problem.trace(system, passive=passive)
    return out


def write_variants(design: Design, system: str, fronts: dict[str, Front], out: Path) -> Path:
    """Write ``idealisations_<system>.json``, ``.csv`` and ``.png``.

    Parameters
    ----------
    design : Design
        The design (its real loop: the softest point of each variant is evaluated there).
    system : str
        The controlled system.
    fronts : dict of str to Front
        The variants' fronts by name (:func:`trace_variants`).
    out : Path
        Output folder (created if needed).

    Returns
    -------
    Path
        The JSON path.
    """
    out.mkdir(parents=True, exist_ok=True)
    evaluator = design.gain_evaluator(system)
    names = design.system(system).controller.parameter_names
    in_real = {}
    for name, fr in fronts.items():
        ok = [p for p in fr.points if p.status == "optimal"]
        if ok:  # the controller's parameters (k1, k2 for eq. 4.14) of the softest point
            k = [ok[-1].parameters.get(n, getattr(ok[-1], n, math.nan)) for n in names]
            in_real[name] = {"point": ok[-1].point} | evaluator(*k, margins=True).to_json()
    doc = {
        "design": design.name,
        "system": system,
        "study": {"digest": design.digest()},
        "variants": {name: fr.to_json() for name, fr in fronts.items()},
        "in_real_loop": in_real,
        "versions": versions(),
    }
    path = out / f"idealisations_{system}.json"
    write_text(path, json_text(doc) + "\n")
    rows = []
    for name, fr in fronts.items():
        for p in fr.to_frame().to_dict("records"):
            rows.append({"variant": name} | p)
    write_csv(pd.DataFrame(rows), out / f"idealisations_{system}.csv")
    fig = plots.front_figure(
        list(fronts.values()),
        f"{design.name}, {system}: each idealisation put back",
        labels=list(fronts),
    )
    save_figure(fig, out / f"idealisations_{system}.png")
    return path


def stored_variants(out: Path | None, design: Design) -> dict[str, dict[str, Any]]:
    """The stored idealisations of ``design`` in ``out``, by system (same digest only).

    Parameters
    ----------
    out : Path or None
        The output folder (``None`` or a missing folder: none).
    design : Design
        The design (its digest).

    Returns
    -------
    dict
        By system: ``{"fronts": {variant: Front}, "in_real_loop": {variant: evaluation
        JSON}}``.
    """
    found: dict[str, dict[str, Any]] = {}
    if out is None or not Path(out).is_dir():
        return found
    for path in sorted(Path(out).glob("idealisations_*.json")):
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if doc.get("study", {}).get("digest") != design.digest():
            continue
        fronts = {name: Front.from_json(fr, str(path)) for name, fr in doc["variants"].items()}
        found[doc["system"]] = {"fronts": fronts, "in_real_loop": doc.get("in_real_loop", {})}
    return found
