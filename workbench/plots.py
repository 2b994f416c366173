"""Figures made from results (never during solving), labelled with units.

Each function takes result objects and returns a ``matplotlib.figure.Figure``; the
caller saves it. The Agg backend is used, so no screen is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from workbench.closed_loop import Simulation  # noqa: E402
from workbench.excitation import PsdComparison  # noqa: E402
from workbench.metrics import Transmissibility  # noqa: E402

__all__ = [
    "psd_figure",
    "transmissibility_figure",
    "time_history_figure",
    "front_figure",
    "gains_figure",
    "step_figure",
]


def psd_figure(comparison: PsdComparison, acc: np.ndarray, fs: float, title: str) -> Figure:
    """Target against generated PSD in one-third-octave bands, and the record (Fig. 7).

    Parameters
    ----------
    comparison
        Band levels of the target and the generated signal.
    acc
        The generated base acceleration, m/s².
    fs
        Its sample rate, Hz.
    title
        Figure title (the spectrum's name).
    """
    fig, (ax_t, ax_p) = plt.subplots(
        1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [1.2, 1]}
    )
    t = np.arange(acc.size) / fs
    ax_t.plot(t, acc, lw=0.4, color="0.25")
    ax_t.set_xlabel("time, s")
    ax_t.set_ylabel("base acceleration, m/s²")
    ax_t.set_title(f"{title}: time history (rms {np.sqrt(np.mean(acc**2)):.3f} m/s²)")
    ax_t.grid(alpha=0.3)
    c = comparison
    keep = np.isfinite(c.target) & (c.target > 1e-6 * np.nanmax(c.target))
    ax_p.loglog(c.centres[keep], c.generated[keep], "-", color="C0", label="generated")
    ax_p.loglog(c.centres[keep], c.target[keep], "--", color="C3", label="target")
    in95 = np.asarray(c.in_95, dtype=bool)
    ax_p.loglog(
        c.centres[in95],
        c.generated[in95],
        "o",
        ms=3,
        color="C0",
        label="bands holding 95 % of the power",
    )
    ax_p.xaxis.set_minor_formatter(NullFormatter())
    ax_p.set_xlabel("frequency (1/3-octave band centre), Hz")
    ax_p.set_ylabel("band-mean PSD, (m/s²)²/Hz")
    ax_p.set_title(f"PSD; max |error| in the 95 % bands {c.max_error_db_95():.2f} dB")
    ax_p.grid(alpha=0.3, which="both")
    ax_p.legend()
    fig.tight_layout()
    return fig


def transmissibility_figure(
    curves: Sequence[tuple[str, Transmissibility]],
    title: str,
    f_range: tuple[float, float] = (0.3, 20),
) -> Figure:
    """|H1| transmissibility and coherence of seat to base acceleration (Fig. 11).

    Parameters
    ----------
    curves : sequence of (str, Transmissibility)
        Each curve's legend label and its transmissibility.
    title : str
        Figure title.
    f_range : tuple of float
        Frequency range drawn, Hz.

    Returns
    -------
    Figure
    """
    fig, (ax_h, ax_c) = plt.subplots(
        2, 1, figsize=(7, 5.5), sharex=True, gridspec_kw={"height_ratios": [2.2, 1]}
    )
    styles = ["-.", "--", "-", ":"]
    for i, (label, tr) in enumerate(curves):
        sel = (tr.f >= f_range[0]) & (tr.f <= f_range[1])
        ax_h.semilogx(tr.f[sel], tr.h1[sel], styles[i % 4], label=label)
        ax_c.semilogx(tr.f[sel], tr.coherence[sel], styles[i % 4], label=label)
    ax_h.axhline(1.0, color="0.6", lw=0.8)
    ax_h.set_ylabel("transmissibility |H1|, –")
    ax_h.set_title(title)
    ax_h.grid(alpha=0.3, which="both")
    ax_h.legend()
    ax_c.set_ylabel("coherence, –")
    ax_c.set_xlabel("frequency, Hz")
    ax_c.set_ylim(0, 1.05)
    ax_c.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def time_history_figure(sim: Simulation, window: float = 20.0) -> Figure:
    """Base and seat acceleration, and suspension deflection, over a window after the transient.

    Parameters
    ----------
    sim : Simulation
        The simulation.
    window : float
        Length of the window drawn, s.

    Returns
    -------
    Figure
    """
    i0 = int(round(sim.transient * sim.fs))
    i1 = min(sim.t.size, i0 + int(round(window * sim.fs)))
    t = sim.t[i0:i1]
    fig, (ax_a, ax_d) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    ax_a.plot(t, sim.base_acc[i0:i1], lw=0.6, color="0.55", label="base")
    ax_a.plot(t, sim.seat_acc[i0:i1], lw=0.8, color="C0", label="seat (mass 1)")
    ax_a.set_ylabel("acceleration, m/s²")
    ax_a.set_title(f"{sim.system}: TFE {sim.tfe:.3f} ({sim.weighting})")
    ax_a.legend(loc="upper right")
    ax_a.grid(alpha=0.3)
    ax_d.plot(t, sim.deflection[i0:i1] * 1e3, lw=0.8, color="C2")
    if sim.travel_limit is not None:
        for s in (-1, 1):
            ax_d.axhline(s * sim.travel_limit * 1e3, color="C3", ls="--", lw=0.8)
    ax_d.set_ylabel("deflection q1 − qs, mm")
    ax_d.set_xlabel("time, s")
    ax_d.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _number_points(
    ax: Axes,
    points: list[tuple[int, float, float]],
    color: str,
    offset: tuple[float, float] = (4, 4),
) -> None:
    """Write each front point's number beside it: ``(number, x, y)`` in the axes' units,
    ``offset`` in points (fronts that cross get different sides)."""
    for number, x, y in points:
        ax.annotate(
            str(number),
            (x, y),
            textcoords="offset points",
            xytext=offset,
            fontsize=7,
            color=color,
        )


#: Markers of the systems' fronts.
_MARKERS = {"semi-active": "s", "active": "o", "ideal": "^", "passive": "D"}
#: Where each front's point numbers sit (points), front by front in turn: on alternating
#: sides of its line, so that the numbers of fronts that run close together stay apart.
_NUMBER_OFFSETS = ((4, 4), (-9, -11), (4, -11))


def front_figure(
    fronts: Sequence,
    title: str,
    passive: dict | None = None,
    lq: Sequence | None = None,
    travel_limit: float | None = None,
    labels: Sequence[str] | None = None,
    constant: dict | None = None,
) -> Figure:
    """Pareto fronts TFE against maximum travel (Fig. 8), with the passive point and LQ.

    Parameters
    ----------
    fronts : sequence of workbench.pareto.Front
        The fronts.
    title : str
        Figure title.
    passive : dict or None
        ``{"tfe", "travel"}`` of the passive seat (m), or ``None`` (taken from a front).
    lq : sequence or None
        Optional ``(label, travel_m, tfe)`` curves of LQ baselines.
    travel_limit : float or None
        The design's travel limit, m.
    labels : sequence of str or None
        A legend label per front (default: its system).
    constant : dict or None
        Constant-input lines by system: ``[(travel m, TFE, label), ...]`` (the element
        with no controller, :mod:`workbench.constant_input`).

    Returns
    -------
    Figure
    """
    fig, ax = plt.subplots(figsize=(7, 4.8))
    colours: dict[str, str] = {}
    for i, fr in enumerate(fronts):
        colours[fr.system] = _draw_front(ax, fr, i, labels)
        passive = passive or fr.passive or None
        travel_limit = travel_limit or fr.travel_limit
    _draw_constant_lines(ax, constant or {}, colours)
    _draw_lq(ax, lq)
    if passive:
        ax.plot(passive["travel"] * 1e3, passive["tfe"], "k*", ms=12, label="passive (calibrated)")
    if travel_limit:
        ax.axvline(travel_limit * 1e3, color="C3", ls=":", lw=1, label="travel limit")
    ax.set_xlabel("suspension travel s_t (max |q1 − qs|), mm")
    ax.set_ylabel("TFE (weighted seat / base), –")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend_below(fig, ax)
    return fig


def _draw_front(ax: Axes, fr, i: int, labels: Sequence[str] | None) -> str:
    """Draw the ``i``-th front of :func:`front_figure` (its optimal points, numbered, with
    bars over fresh records); returns its colour."""
    pts = [p for p in fr.points if p.status == "optimal"]
    x = [p.travel * 1e3 for p in pts]
    y = [p.tfe for p in pts]
    label = fr.system if labels is None else labels[i]
    if labels is None and fr.system == "passive":
        label = _passive_label(fr)
    marker = _MARKERS.get(fr.system, "o") if labels is None else "os^vD<>"[i % 7]
    style = {"color": "0.35"} if fr.system == "passive" and labels is None else {}
    (line,) = ax.plot(x, y, "-", marker=marker, ms=5, label=label, **style)
    stats = [p for p in pts if np.isfinite(getattr(p, "tfe_p95", np.nan))]
    if stats:  # over fresh records: the mean, with a bar up to the 95th percentile
        mx = np.array([p.travel_mean for p in stats]) * 1e3
        my = np.array([p.tfe_mean for p in stats])
        ax.errorbar(
            mx,
            my,
            xerr=[np.zeros_like(mx), np.array([p.travel_p95 for p in stats]) * 1e3 - mx],
            yerr=[np.zeros_like(my), np.array([p.tfe_p95 for p in stats]) - my],
            fmt="none",
            ecolor=line.get_color(),
            alpha=0.45,
            lw=1,
            capsize=2,
        )
    _number_points(
        ax,
        [(p.point, p.travel * 1e3, p.tfe) for p in pts],
        color=line.get_color(),
        offset=_NUMBER_OFFSETS[i % len(_NUMBER_OFFSETS)],
    )
    return line.get_color()


def _draw_constant_lines(ax: Axes, constant: dict, colours: dict[str, str]) -> None:
    """The constant-input lines, dotted in their system's colour, their ends labelled."""
    for system, pts in constant.items():
        xs = [t * 1e3 for t, _, _ in pts]
        color = colours.get(system, "0.45")
        ax.plot(
            xs,
            [f for _, f, _ in pts],
            ":",
            marker="x",
            ms=5,
            color=color,
            label=f"{system} element, no controller",
        )
        for t, f, text in (pts[0], pts[-1]):  # the ends of the line: the input's range
            ax.annotate(
                text,
                (t * 1e3, f),
                textcoords="offset points",
                xytext=(4, 3),
                fontsize=6,
                color=color,
            )


def _draw_lq(ax: Axes, lq: Sequence | None) -> None:
    """The LQ baselines' ``(label, travel m, TFE)`` curves, in :data:`LQ_STYLES`."""
    for j, (label, travel, tfe) in enumerate(lq or []):
        ax.plot(
            np.asarray(travel) * 1e3, tfe, LQ_STYLES[j % len(LQ_STYLES)], color="0.3", label=label
        )


def _legend_below(fig: Figure, ax: Axes) -> None:
    """The legend in two columns below the axes, clear of the data."""
    handles, _ = ax.get_legend_handles_labels()
    rows = (len(handles) + 1) // 2
    fig.set_size_inches(7.5, 4.8 + 0.22 * rows)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7, frameon=False)
    fig.tight_layout()


def _passive_label(front) -> str:
    """The passive front's legend label, naming what it varied."""
    names = {"cs": "c_s", "ds": "d_s"}
    varied = ", ".join(names.get(n, n) for n in front.settings.bounds)
    return f"passive front ({varied} varied)"


#: Line styles of the LQ baselines, in the order they are given.
LQ_STYLES = ("--", "-.", ":")


def front_rms_figure(
    fronts: Sequence,
    title: str,
    passive: dict | None = None,
    lq: Sequence | None = None,
) -> Figure:
    """The fronts against the **rms** travel, with the LQ baselines at their rms travel.

    The LQ designs minimise a mean square (E[a_w²] + ρ E[s²]), the fronts a maximum: the
    two figures together put them on equal terms.

    Parameters
    ----------
    fronts
        :class:`workbench.pareto.Front` objects (their points' ``travel_rms``).
    title
        Figure title.
    passive
        ``{"tfe", "travel_rms"}`` of the calibrated passive seat (m), or ``None``.
    lq
        ``(label, travel_rms_m, tfe)`` curves.
    """
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for fr in fronts:
        pts = [p for p in fr.points if p.status == "optimal"]
        label = _passive_label(fr) if fr.system == "passive" else fr.system
        style = {"color": "0.35"} if fr.system == "passive" else {}
        ax.plot(
            [p.travel_rms * 1e3 for p in pts],
            [p.tfe for p in pts],
            "-",
            marker=_MARKERS.get(fr.system, "o"),
            ms=5,
            label=label,
            **style,
        )
    _draw_lq(ax, lq)
    if passive:
        ax.plot(
            passive["travel_rms"] * 1e3, passive["tfe"], "k*", ms=12, label="passive (calibrated)"
        )
    ax.set_xlabel("suspension travel, rms of q1 − qs, mm")
    ax.set_ylabel("TFE (weighted seat / base), –")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend_below(fig, ax)
    return fig


def gains_figure(front, title: str) -> Figure:
    """The optimal decision variables against the point number (Figs 9–10): the gains
    k1, k2 and any of the seat's own parameters the front varies (c_s, d_s).

    Parameters
    ----------
    front : workbench.pareto.Front
        The front.
    title : str
        Figure title (the design's name).

    Returns
    -------
    Figure
    """
    pts = [p for p in front.points if p.status == "optimal"]
    names = list(front.settings.bounds)
    labels = {"k1": "k1, kN/m", "k2": "k2, kN s/m", "cs": "c_s, kN/m", "ds": "d_s, kN s/m"}
    fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 3.4), squeeze=False)
    no = [p.point for p in pts]
    for j, (a, name) in enumerate(zip(axes[0], names, strict=True)):
        values = [p.parameters.get(name, getattr(p, name, math.nan)) for p in pts]
        # another controller structure's gains in k (units of the gain), its filters'
        # corners (Hz) and dampings (–) as they are
        scale = 1.0 if name.startswith(("f_", "zeta_")) else 1e3
        a.plot(no, [v / scale for v in values], "o-", color=f"C{j}")
        default = f"{name}, Hz" if name.startswith("f_") else f"{name} / 1e3"
        a.set_ylabel(labels.get(name, name if name.startswith("zeta_") else default))
        a.set_xlabel("Pareto point No.")
        a.set_xticks(range(1, max(no, default=1) + 1))
        a.grid(alpha=0.3)
    what = "gains" if front.settings.controlled else "seat parameters"
    fig.suptitle(f"{title}: optimal {what} of the {front.system} front")
    fig.tight_layout()
    return fig


def step_figure(steps: dict, title: str) -> Figure:
    """Step response of the controlled seats and the force error (Fig. 12).

    Parameters
    ----------
    steps
        ``{system: Simulation}`` of :meth:`workbench.closed_loop.ClosedLoop.step_response`.
    title
        Figure title.
    """
    fig, (ax_x, ax_e) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    styles = {"semi-active": "--", "active": "-", "ideal": ":"}
    for system, sim in steps.items():
        q1 = (sim.deflection + sim.qs) * 1e3
        ax_x.plot(sim.t, q1, styles.get(system, "-"), label=system)
        err = sim.extra["force_desired_N"] - sim.force
        ax_e.plot(sim.t, err, styles.get(system, "-"), label=system)
    any_sim = next(iter(steps.values()))
    ax_x.plot(any_sim.t, any_sim.qs * 1e3, color="0.6", lw=0.8, label="base q_s")
    ax_x.set_ylabel("seat q1, mm")
    ax_x.set_title(title)
    ax_x.grid(alpha=0.3)
    ax_x.legend()
    ax_e.set_ylabel("force error F_desired − F_a, N")
    ax_e.set_xlabel("time, s")
    ax_e.grid(alpha=0.3)
    ax_e.legend()
    fig.tight_layout()
    return fig


def grid_check_figure(check, front, title: str) -> Figure:
    """A front over the grid of gains it was checked against (TFE against travel).

    Parameters
    ----------
    check
        :class:`workbench.verify.GridCheck`.
    front
        The :class:`workbench.pareto.Front` checked.
    title
        Figure title.
    """
    fig, ax = plt.subplots(figsize=(7, 4.8))
    ok = [g for g in check.grid if g["status"] == "ok"]
    other = [g for g in check.grid if g["status"] == "margin"]
    ax.plot(
        [g["travel"] * 1e3 for g in ok],
        [g["tfe"] for g in ok],
        ".",
        color="0.6",
        ms=4,
        label=f"grid {check.n}×{check.n}: stable with margin ({len(ok)})",
    )
    if other:
        ax.plot(
            [g["travel"] * 1e3 for g in other],
            [g["tfe"] for g in other],
            "x",
            color="0.8",
            ms=3,
            label=f"grid: stable, margin not met ({len(other)})",
        )
    pts = [p for p in front.points if p.status == "optimal"]
    ax.plot([p.travel * 1e3 for p in pts], [p.tfe for p in pts], "o-", color="C0", label="front")
    for c in check.points:
        if c.beaten:
            ax.plot(c.travel * 1e3, c.tfe, "o", mfc="none", mec="C3", ms=10)
    verdict = "no point beaten" if check.passed else "points beaten (red rings)"
    if pts:  # the region of the front; the grid's worst pairs lie far outside it
        ax.set_xlim(0, 1.25 * max(p.travel for p in pts) * 1e3)
        ax.set_ylim(0, 1.3 * max(p.tfe for p in pts))
    ax.set_xlabel("maximum suspension travel, mm")
    ax.set_ylabel("TFE (ISO 2631-1 weighted), –")
    ax.set_title(f"{title}: {front.system} front against the grid, {verdict}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def robust_figure(front, own: dict, title: str) -> Figure:
    """A robust front beside each occupant's own front (TFE against maximum travel).

    Parameters
    ----------
    front
        :class:`workbench.robust.RobustFront`.
    own
        Occupant mass (kg) → that occupant's own :class:`workbench.pareto.Front`.
    title
        Figure title.
    """
    fig, ax = plt.subplots(figsize=(7.5, 5))
    pts = [p for p in front.points if p.status == "optimal"]
    for j, m in enumerate(front.masses):
        color = f"C{j}"
        fr = own.get(m)
        if fr is not None:
            ok = [p for p in fr.points if p.status == "optimal"]
            ax.plot(
                [p.travel * 1e3 for p in ok],
                [p.tfe for p in ok],
                "-",
                color=color,
                lw=1,
                alpha=0.7,
                label=f"{m:g} kg: its own front",
            )
        ax.plot(
            [p.travels[j] * 1e3 for p in pts],
            [p.tfe[j] for p in pts],
            "o",
            color=color,
            ms=4,
            mfc="none",
            label=f"{m:g} kg at the robust gains",
        )
    ax.plot(
        [p.travel * 1e3 for p in pts],
        [p.objective for p in pts],
        "k-s",
        ms=5,
        lw=2,
        label=f"robust front ({front.objective} TFE, worst travel)",
    )
    _number_points(ax, [(p.point, p.travel * 1e3, p.objective) for p in pts], color="0.3")
    ax.axvline(front.travel_limit * 1e3, color="C3", ls=":", lw=1, label="travel limit")
    ax.set_xlabel("suspension travel s_t (max |q1 − qs|), mm")
    ax.set_ylabel("TFE (weighted seat / base), –")
    ax.set_title(f"{title}: robust {front.system} front over occupants")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig
