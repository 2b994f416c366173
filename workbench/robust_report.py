"""The robust front beside each occupant's own front: figure and Markdown report."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from workbench import plots
from workbench.outputs import save_figure, write_json, write_text
from workbench.robust_front import RobustFront
from workbench.studies import Design

__all__ = ["own_fronts", "write_robust_report"]


def own_fronts(problem: Any, progress: Callable[[str], None] | None = None) -> dict:
    """Each occupant's own front (its nominal ε-constraint front), for the comparison.

    Parameters
    ----------
    problem : RobustProblem
        The robust problem (:class:`workbench.robust.RobustProblem`): its scenarios'
        own ParetoProblems trace the fronts, with the same settings (points, starts,
        bounds, margin).
    progress
        Called with one line per occupant.

    Returns
    -------
    dict
        Occupant mass (kg) → :class:`workbench.pareto.Front`.
    """
    say = progress or (lambda _line: None)
    out = {}
    for j, (m, p) in enumerate(zip(problem.masses, problem.problems, strict=True), 1):
        t0 = time.perf_counter()
        out[m] = p.trace(problem.system)
        say(
            f"  own front of the {m:g} kg occupant ({j}/{len(problem.masses)}): "
            f"{time.perf_counter() - t0:.0f} s"
        )
    return out


def _robust_rows(front: RobustFront) -> list[str]:
    """The report's table rows of the robust front, one per point."""
    rows = []
    for p in front.points:
        if p.status != "optimal":
            rows.append(f"| {p.point} | {p.status} |" + " |" * (3 + len(front.masses)))
            continue
        cells = " | ".join(
            f"{t:.3f} / {s * 1e3:.2f}" for t, s in zip(p.tfe, p.travels, strict=True)
        )
        if math.isfinite(p.k1) and math.isfinite(p.k2):
            gains = f"{p.k1:.0f} | {p.k2:.0f}"
        else:  # another controller structure: its parameters in the first cell
            gains = ", ".join(f"{n} = {v:.4g}" for n, v in p.parameters.items()) + " | –"
        rows.append(f"| {p.point} | {gains} | {p.objective:.3f} | {p.travel * 1e3:.2f} | {cells} |")
    return rows


def _own_rows(front: RobustFront, own: dict) -> list[str]:
    """The report's table rows of each occupant's own front and its price."""
    own_rows = []
    for m, fr in own.items():
        ok = [q for q in fr.points if q.status == "optimal"]
        best = min(ok, key=lambda q: q.tfe) if ok else None
        worst_here = [p.tfe[front.masses.index(m)] for p in front.points if p.status == "optimal"]
        price = (
            f"{(min(worst_here) / best.tfe - 1) * 100:+.1f} %"
            if best is not None and worst_here
            else "–"
        )
        own_rows.append(
            f"| {m:g} | {len(ok)} | "
            + (f"{best.tfe:.3f} at {best.travel * 1e3:.2f} mm" if best else "–")
            + f" | {price} |"
        )
    return own_rows


def write_robust_report(design: Design, front: RobustFront, own: dict, out: str | Path) -> Path:
    """The robust front beside the occupants' own fronts: figure and Markdown report.

    Writes ``robust_<system>.png``, ``robust_<system>.md`` and each own front as
    ``robust_own_<system>_<mass>kg.json`` to ``out``.

    Parameters
    ----------
    design
        The nominal design.
    front
        The robust front.
    own
        Occupant mass (kg) → that occupant's own front (:func:`own_fronts`).
    out
        Output folder.

    Returns
    -------
    Path
        The report's path.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tag = front.system
    for m, fr in own.items():
        write_json(out / f"robust_own_{tag}_{m:g}kg.json", fr.to_json())
    save_figure(plots.robust_figure(front, own, design.name), out / f"robust_{tag}.png")
    head = " | ".join(f"{m:g} kg TFE / travel, mm" for m in front.masses)
    rows, own_rows = _robust_rows(front), _own_rows(front, own)
    text = f"""# {design.name}: robust {tag} front over occupants

One set of gains for the occupants {", ".join(f"{m:g}" for m in front.masses)} kg: each
point minimises the {front.objective} TFE over them with the travel bound ε and the
margin rule (every mode's damping ratio at least {front.margin["min_damping"]:g}, also with
{front.margin["extra_delay"] * 1e3:g} ms more delay) kept for every occupant (one NLP over all of
them), every number re-evaluated on each occupant's exact model. Beside it, each
occupant's own front: what the gains tuned for that occupant alone would give.

![robust front](robust_{tag}.png)

## The robust front

| No. | k1, N/m | k2, N s/m | {front.objective} TFE | worst travel, mm | {head} |
|---|---|---|---|---|---|{"---|" * len(front.masses)}
{chr(10).join(rows)}

## Each occupant's own front

| occupant, kg | points | least TFE (its own No. N) | its best on the robust front |
|---|---|---|---|
{chr(10).join(own_rows)}

The last column is the price of one design for all: that occupant's least TFE over
the robust front's points, relative to the least TFE its own gains reach.
"""
    path = out / f"robust_{tag}.md"
    write_text(path, text)
    return path
