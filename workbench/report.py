"""Writing results: evaluation files, fronts, and the text of ``report.md``.

Everything lands in one output folder (``results/<design>/`` by default): tables
(CSV), ``summary.json`` (with the resolved study and the package versions), figures
(PNG) and ``report.md``. Each file is written as soon as its result exists, so a
later failure loses nothing already computed.

The comparison of the systems and the writing of ``report.md`` sit one floor up, in
:func:`workbench.compare.write_run_report`; this module gives it the report's text
(:func:`run_report_markdown`). The ground floor of every file written here (atomic
writes, :func:`~workbench.outputs.write_json`, :func:`~workbench.outputs.save_figure`,
:func:`~workbench.outputs.versions`) is :mod:`workbench.outputs`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench import excitation as exc
from workbench import metrics, plots
from workbench.closed_loop import Simulation
from workbench.errors import InputError
from workbench.idealisations import stored_variants
from workbench.lq_sampled import LABELS
from workbench.outputs import save_figure, versions, write_csv, write_json
from workbench.record_input import WELCH_SEGMENT
from workbench.stability import DELAY_SEARCH_MAX, GAIN_SEARCH_MAX
from workbench.studies import Design

__all__ = [
    "write_evaluation",
    "write_front",
    "write_gain_table",
    "write_grid_check",
    "write_input_psd",
    "run_report_markdown",
    "versions",
    "save_figure",
    "write_json",
]


def _prepare(out: Path) -> Path:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the output folder {out}: {err.strerror}") from None
    return out


def write_evaluation(design: Design, sim: Simulation, out: Path) -> Path:
    """Write one evaluation: time series, summary and figures.

    Files: ``timeseries_<system>.csv`` (SI units in the column names),
    ``summary_<system>.json`` and ``summary.json`` (metrics, resolved study, versions),
    ``input_psd.png`` (target against generated PSD, the paper's Fig. 7),
    ``transmissibility_<system>.png`` (|H1| with coherence, Fig. 11) and
    ``time_history_<system>.png``.

    Parameters
    ----------
    design : Design
        The study.
    sim : Simulation
        Its simulation.
    out : Path
        Output folder (created if needed).

    Returns
    -------
    Path
        ``out``.
    """
    out = _prepare(out)
    tag = sim.system.replace(" ", "_")
    write_csv(sim.to_frame(), out / f"timeseries_{tag}.csv")
    summary = {"design": design.name} | sim.summary(design.suspension.travel_kind)
    doc = summary | {"study": design.describe(), "versions": versions()}
    write_json(out / f"summary_{tag}.json", doc)
    write_json(out / "summary.json", doc)
    f_range = write_input_psd(design, out)
    tr = metrics.transmissibility(sim.base_acc, sim.seat_acc, sim.fs, transient=sim.transient)
    write_csv(tr.to_frame(), out / f"transmissibility_{tag}.csv")
    save_figure(
        plots.transmissibility_figure(
            [(sim.system, tr)], f"{design.name}: seat / base acceleration", f_range
        ),
        out / f"transmissibility_{tag}.png",
    )
    save_figure(plots.time_history_figure(sim), out / f"time_history_{tag}.png")
    return out


def write_gain_table(doc: dict[str, Any], out: Path) -> Path:
    """Write the evaluation of a gains file: ``gains_<system>.csv`` and ``.json``.

    Parameters
    ----------
    doc : dict
        The evaluation as JSON: ``system`` and ``results`` (one record per gain pair).
    out : Path
        Output folder (created if needed).

    Returns
    -------
    Path
        The CSV's path.
    """
    out = _prepare(out)
    tag = doc["system"]
    rows = [  # the controller's parameters as columns of their own
        {k: v for k, v in r.items() if k != "parameters"} | dict(r.get("parameters") or {})
        for r in doc["results"]
    ]
    write_csv(pd.DataFrame(rows), out / f"gains_{tag}.csv")
    write_json(out / f"gains_{tag}.json", doc)
    return out / f"gains_{tag}.csv"


def write_front(design: Design, front: Any, out: Path, tag: str | None = None) -> Path:
    """Write a front: ``pareto_<tag>.json`` and ``.csv`` and its figures (Figs 8–10).

    ``tag`` defaults to the front's system (the file ``workbench compare`` reuses); the
    points of ``workbench pareto --epsilon`` go to ``pareto_<system>_epsilon.*`` so that
    they never stand in for the traced front.

    Parameters
    ----------
    design : Design
        The study.
    front : workbench.pareto.Front
        The front.
    out : Path
        Output folder (created if needed).
    tag : str or None
        The files' tag (default: the front's system).

    Returns
    -------
    Path
        The JSON path.
    """
    out = _prepare(out)
    tag = tag or front.system
    path = out / f"pareto_{tag}.json"
    write_json(path, front.to_json() | {"study": design.describe(), "versions": versions()})
    write_csv(front.to_frame(), out / f"pareto_{tag}.csv")
    save_figure(plots.front_figure([front], design.name), out / f"pareto_{tag}.png")
    save_figure(plots.gains_figure(front, design.name), out / f"pareto_gains_{tag}.png")
    return path


def write_grid_check(
    design: Design, front: Any, check: Any, out: Path, kind: str = "grid_check"
) -> Path:
    """Write a front's grid check: ``grid_check_<system>.json``, ``.csv`` and figure
    (``kind = "random_check"``: the random check's, without the grid's figure).

    Parameters
    ----------
    design : Design
        The study.
    front : workbench.pareto.Front
        The front checked.
    check : workbench.verify.GridCheck
        Its check against the grid of gains.
    out : Path
        Output folder (created if needed).
    kind : str
        The files' stem: ``"grid_check"`` or ``"random_check"``.

    Returns
    -------
    Path
        The JSON path.
    """
    out = _prepare(out)
    tag = front.system
    path = out / f"{kind}_{tag}.json"
    write_json(path, check.to_json() | {"study": design.describe(), "versions": versions()})
    write_csv(check.to_frame(), out / f"{kind}_{tag}.csv")
    if kind == "grid_check":
        figure = plots.grid_check_figure(check, front, design.name)
        save_figure(figure, out / f"grid_check_{tag}.png")
    return path


def input_comparison(design: Design) -> exc.PsdComparison:
    """Target against generated input PSD of a design in 1/3-octave bands (Fig. 7).

    For a measured record the "target" is the shaping filter fitted to the record's Welch
    PSD (the model the LQ curve is designed on), and the record is compared with it
    (Hann segments: the record is not periodic).

    Parameters
    ----------
    design : Design
        The study.

    Returns
    -------
    workbench.excitation.PsdComparison
    """
    e = design.excitation
    acc = design.base_motion().acceleration
    if e.spectrum is not None:
        return exc.psd_comparison(acc, e.fs, e.spectrum)
    sf = design.shaping_filter()
    f = np.linspace(0.0, e.fs / 2, 4001)[1:]
    fitted = exc.Spectrum.from_table(f, sf.psd(f), name="shaping filter fitted to the record")
    nper = int(min(acc.size, round(WELCH_SEGMENT * e.fs)))
    return exc.psd_comparison(acc, e.fs, fitted, nperseg=nper, window="hann")


def write_input_psd(design: Design, out: Path) -> tuple[float, float]:
    """Write ``input_psd.png`` and ``input_psd_bands.csv`` (the input's PSD in 1/3-octave
    bands against its target: the spectrum, or for a record the shaping filter fitted to
    its Welch PSD).

    Parameters
    ----------
    design : Design
        The study.
    out : Path
        Output folder (it must exist).

    Returns
    -------
    tuple of float
        The band range holding 95 % of the power, Hz.
    """
    comp = input_comparison(design)
    title = design.name + (" (measured record)" if design.excitation.record else "")
    save_figure(
        plots.psd_figure(comp, design.base_motion().acceleration, design.excitation.fs, title),
        out / "input_psd.png",
    )
    write_csv(comp.to_frame(), out / "input_psd_bands.csv")
    return input_band(comp)


def input_source(design: Design) -> str:
    """One sentence on where the input comes from and what was done to it.

    Parameters
    ----------
    design : Design
        The study.

    Returns
    -------
    str
    """
    e = design.excitation
    if e.record is None:
        return (
            f"a record synthesised from the spectrum `{e.spectrum_source}` ({e.duration:g} s "
            f"at {e.fs:g} Hz, seed {e.seed})"
        )
    info = design.measured_record().info
    res = info["resampled"]
    steps = [f"{info['duration_s']:g} s at {e.fs:g} Hz"]
    if res:
        steps.append(f"resampled from {res['from_hz']:g} Hz (zero-phase polyphase FIR)")
    trim = info["reader"].get("trim_s")
    if trim:
        steps.append(f"trimmed to [{trim[0]:g}, {trim[1]:g}] s")
    if info.get("duration_kept_s"):
        steps.append(f"cut to its first {info['duration_kept_s']:g} s")
    steps.append(
        f"mean removed ({info['mean_removed_m_per_s2']:.4g} m/s²: the sensor's offset, and "
        "gravity on a vertical channel)"
    )
    if e.rms is not None:
        steps.append(f"scaled to {e.rms:g} m/s² rms")
    return (
        f"the measured record `{e.record.name}` (SHA-256 `{info['sha256'][:16]}…`, read by the "
        f"{info['form']} form): " + "; ".join(steps)
    )


def input_band(comp: exc.PsdComparison) -> tuple[float, float]:
    """Frequency range (Hz) of the bands that hold 95 % of the input power.

    Parameters
    ----------
    comp : workbench.excitation.PsdComparison
        The input's band levels (:func:`input_comparison`).

    Returns
    -------
    tuple of float
        Lower and upper edge of those bands, Hz.
    """
    sel = np.asarray(comp.in_95, dtype=bool)
    return float(comp.lower[sel].min()), float(comp.upper[sel].max())


TABLE1_HEAD = (
    "| system | TFE | TFE mean / p95 | travel, mm | travel p95, mm | rms travel, mm | k1, N/m "
    "| k2, N s/m | c_s, N/m | d_s, N s/m | end-stop contacts | peak seat acceleration, m/s² "
    "| ζ_min | delay margin, ms |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def table1_rows(comp: Any, design: Design) -> str:
    """Table 1's rows as markdown (:meth:`workbench.compare.Comparison.table1`).

    Parameters
    ----------
    comp : workbench.compare.Comparison
        The comparison.
    design : Design
        Its study (the seat's parameters a row did not vary).

    Returns
    -------
    str
        One line per row, under :data:`TABLE1_HEAD`.
    """
    cs0, ds0 = design.suspension.cs, design.suspension.ds
    lines = []
    for r in comp.table1():
        stats = (
            f"{r.tfe_mean:.3f} / {r.tfe_p95:.3f}"
            if math.isfinite(r.tfe_mean) and math.isfinite(r.tfe_p95)
            else "–"
        )
        p95 = f"{r.travel_p95 * 1e3:.2f}" if math.isfinite(r.travel_p95) else "–"
        gains = _gain_cells(r.k1, r.k2, r.parameters) if r.point else "– | –"
        c, d = (cs0, ds0) if r.system == "passive" else design.suspension_of(r.system)
        seat = f"{r.parameters.get('cs', c):.0f} | {r.parameters.get('ds', d):.0f}"
        lines.append(
            f"| {r.label or r.system} | {r.tfe:.3f} | {stats} | {r.travel * 1e3:.2f} | {p95} | "
            f"{r.travel_rms * 1e3:.2f} | {gains} | {seat} | {r.end_stop_contacts} | "
            f"{_num(r.peak_acceleration, 3)} | {_num(r.damping_min, 3)} | {_ms(r.delay_margin)} |"
        )
    return "\n".join(lines)


def run_report_markdown(design: Design, comp: Any, out: Path, warning: str = "") -> str:
    """The text of ``report.md`` of a run (:func:`workbench.compare.write_run_report`).

    Parameters
    ----------
    design : Design
        The study.
    comp : workbench.compare.Comparison
        Its comparison.
    out : Path
        The output folder (its stored idealisations, :func:`idealisations_section`).
    warning : str
        Text after the verdict (the travel warning), or empty.

    Returns
    -------
    str
        The markdown.
    """
    e = design.excitation
    kind = design.suspension.travel_kind
    rows = table1_rows(comp, design)
    fronts = front_tables(comp)
    lq = _lq_text(comp, design)
    verdict = _verdict(comp, design)
    loop = loop_section(design)
    ideal = idealisations_section(out, design) + constant_section(comp)
    return f"""# {design.name}

{design.description}

Axis {design.axis}, weighting {design.weighting}, links to immovable parts on the
{design.body.anchors} frame. Travel is `{kind}` |q1 − qs| after a {e.transient:g} s
transient; every number is from the exact model (exact control-element rules) on
{input_source(design)}.

## Which suspension

{verdict}{warning}

## Table 1

{TABLE1_HEAD}
{rows}

## The loop

{loop}

## Pareto fronts

![fronts](fronts.png)
{lq}{fronts}{ideal}
## Transmissibility (Fig. 11)

![transmissibility](transmissibility.png)

## Step response (Fig. 12)

![step response](step_response.png)

## Input

{_input_text(design)} Drift-removal high-pass {e.highpass_hz:g} Hz of order
{e.highpass_order}, applied alike to acceleration, velocity and displacement.

![input PSD](input_psd.png)

## Model

{_model_text(design)}"""


def front_tables(comp: Any) -> str:
    """Each front's gains figure and the table of its points, as markdown.

    Parameters
    ----------
    comp : workbench.compare.Comparison
        The comparison (its fronts).

    Returns
    -------
    str
        One ``###`` section per front.
    """
    fronts = ""
    for system, fr in comp.fronts.items():
        fronts += f"\n### {system}\n\n![gains](pareto_gains_{system}.png)\n\n"
        fronts += (
            "| No. | TFE | travel, mm | rms travel, mm | k1, N/m | k2, N s/m "
            "| TFE mean / p95 over fresh records | travel p95, mm | ζ_min | delay margin, ms "
            "| gain margin |\n"
        )
        fronts += "|---|---|---|---|---|---|---|---|---|---|---|\n"
        for pt in fr.points:
            if pt.status != "optimal":
                fronts += f"| {pt.point} | {pt.status} | | | | | | | | | |\n"
                continue
            spread = (
                f"{pt.tfe_mean:.3f} / {pt.tfe_p95:.3f} | {pt.travel_p95 * 1e3:.2f}"
                + (" (over the limit)" if pt.travel_p95_over_limit else "")
                if math.isfinite(pt.tfe_p95)
                else "– | –"
            )
            flag = " (dominated)" if pt.dominated else ""
            fronts += (
                f"| {pt.point}{flag} | {pt.tfe:.3f} | {pt.travel * 1e3:.2f} | "
                f"{pt.travel_rms * 1e3:.2f} | {_gain_cells(pt.k1, pt.k2, pt.parameters)} | "
                f"{spread} | "
                f"{_num(pt.damping_min, 3)} | {_ms(pt.delay_margin)} | "
                f"{_gain(pt.gain_margin)} |\n"
            )
    return fronts


def _gain_cells(k1: float | None, k2: float | None, parameters: dict[str, float]) -> str:
    """The two gain cells of a table row: k1 and k2 (eq. 4.14), or for another controller
    structure its parameters by name in the first cell (the second "–")."""
    if k1 is not None and k2 is not None and math.isfinite(k1) and math.isfinite(k2):
        return f"{k1:.0f} | {k2:.0f}"
    own = {n: v for n, v in parameters.items() if n not in ("cs", "ds")}
    if not own:
        return "– | –"
    return ", ".join(f"{n} = {v:.4g}" for n, v in own.items()) + " | –"


def _lq_text(comp: Any, design: Design) -> str:
    """The LQ baselines' paragraph, their table and the figure at equal rms travel."""
    lq = ""
    if comp.lq:
        lq = (
            "\nThe LQ curve is full-information state feedback (it feeds back the shaping "
            "filter's states) on E[a_w²] + ρ E[s²] + r E[u²], evaluated in the time domain "
            "on white noise through the shaping filter (docs/science.md §6).\n"
        )
    if comp.lq_sampled:
        lq += lq_sampled_section(comp, design)
    return lq + "\n![fronts at equal rms travel](fronts_rms.png)\n"


def _model_text(design: Design) -> str:
    """The model's tables: the body's parameters and each system's control element."""
    body_rows = "\n".join(f"| {k} | {v:g} |" for k, v in design.parameters.items())
    elements = "\n".join(
        f"| {name} | {spec.element.__class__.__name__} | `{spec.source or 'built in'}` |"
        for name, spec in design.systems.items()
    )
    refit = (
        "\nThe fitted elements were identified afresh from the measured data for this run "
        f"(`workbench run --refit`): `{design.element_dir}`.\n"
        if design.element_dir is not None
        else ""
    )
    return f"""| parameter | value (SI) |
|---|---|
{body_rows}
| travel limit | {design.suspension.travel_limit:g} |

| system | control element | fitted parameters from |
|---|---|---|
{elements}
{refit}"""


def lq_sampled_section(comp: Any, design: Design) -> str:
    """The sampled LQ baselines (:mod:`workbench.lq_sampled`) as markdown.

    Parameters
    ----------
    comp : workbench.compare.Comparison
        The comparison (its ``lq_sampled``).
    design : Design
        Its study (the loop's timing).

    Returns
    -------
    str
        The table, or empty when no baseline has points.
    """
    kinds = [k for k, v in comp.lq_sampled.items() if v]
    if not kinds:
        return ""
    t = design.timing
    head = (
        "\nBeside it, on the loop's own terms (controller at "
        f"{1 / t.period:g} Hz, {t.delay * 1e3:g} ms of dead time, the force clipped at the "
        "ideal actuator's limit), the same travel weights ρ:\n\n"
        "| ρ, s⁻⁴ | "
        + " | ".join(f"{LABELS[k]}: TFE / travel, mm / rms travel, mm" for k in kinds)
        + " |\n|---|"
        + "---|" * len(kinds)
        + "\n"
    )
    lines = []
    for i, p0 in enumerate(comp.lq_sampled[kinds[0]]):
        cells = []
        for k in kinds:
            p = comp.lq_sampled[k][i]
            cells.append(
                f"{p.tfe:.3f} / {p.travel * 1e3:.2f} / {p.travel_rms * 1e3:.2f}"
                + (f" (clipped {p.clipped * 100:.1f} %)" if p.clipped > 0 else "")
                if math.isfinite(p.tfe)
                else "diverges"
            )
        lines.append(f"| {p0.weight:.3g} | " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


def _input_text(design: Design) -> str:
    e = design.excitation
    if e.record is None:
        return f"Spectrum `{e.spectrum_source}`; the figure: target against generated."
    return (
        f"Input: {input_source(design)}. The figure: the record's PSD (Welch, Hann segments of "
        f"{WELCH_SEGMENT:g} s, 50 % overlap) against the shaping filter fitted to it (the "
        "model of the LQ curve)."
    )


def _num(value: float, digits: int) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _ms(value: float) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    if value >= DELAY_SEARCH_MAX:
        return f"≥ {DELAY_SEARCH_MAX * 1e3:g}"
    return f"{value * 1e3:.1f}"


def _gain(value: float) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"≥ {GAIN_SEARCH_MAX:g}" if value >= GAIN_SEARCH_MAX else f"{value:.3g}"


def loop_section(design: Design) -> str:
    """What the loop assumes, as markdown: timing, sensors and the margin rule.

    Parameters
    ----------
    design : Design
        The study (its ``[loop]`` and its systems' sensors and rules).

    Returns
    -------
    str
    """
    t = design.timing
    m, frac = t.plant_delay
    lines = [
        f"The controller samples its sensors at **{t.rate:g} Hz** and its command reaches "
        f"the element **{t.delay * 1e3:g} ms** later (`[loop] delay`: {m} sample(s) of the "
        f"{design.excitation.fs:g} Hz record"
        + (f" and {frac * 1e3:.3g} ms more, split exactly within the sample" if frac else "")
        + "), held until the next command arrives. The elements' own lags are theirs.",
        "",
        "| system | seat velocity | stroke sensor | accelerometer | margin rule |",
        "|---|---|---|---|---|",
    ]
    for name, spec in design.systems.items():
        ch = spec.sensor
        if ch.kind == "accelerometer":
            vel = f"integrated accelerometer, high-pass {ch.highpass_hz:g} Hz"
        else:
            vel = "**ideal** (the state itself: an idealisation)"
        r = spec.settings.rule
        rule = (
            f"ζ ≥ {r.min_damping:g} at {t.delay * 1e3:g} and {(t.delay + r.extra_delay) * 1e3:g} ms"
        )
        if r.margin is not None:
            rule += f"; abscissa ≤ −{r.margin:g} 1/s"
        acc = _sensor(ch.accelerometer, "m/s²") if ch.kind == "accelerometer" else "–"
        lines.append(f"| {name} | {vel} | {_sensor(ch.deflection, 'm')} | {acc} | {rule} |")
    lines += [
        "",
        "ζ_min: the least damping ratio of the loop linearised at rest and sampled with its "
        "delay; delay margin: the largest extra dead time that keeps it stable; gain margin: "
        "the largest factor on the command's feedback that does (docs/science.md §8).",
    ]
    return "\n".join(lines)


def constant_section(comp: Any) -> str:
    """The elements with no controller (the constant-input lines), as markdown.

    Parameters
    ----------
    comp : workbench.compare.Comparison
        The comparison (its ``constant`` lines and rows).

    Returns
    -------
    str
        One ``###`` section per line, or empty.
    """
    text = ""
    for system, pts in comp.constant.items():
        row = comp.rows.get(system)
        rows = "\n".join(
            f"| {', '.join(f'{k} {v:g}' for k, v in p.inputs.items())} | {p.tfe:.3f} | "
            f"{p.travel * 1e3:.2f} | {p.end_stop_contacts} |"
            for p in pts
        )
        verdict = ""
        if row is not None:
            within = [p for p in pts if p.travel <= row.travel * (1 + 1e-9)]
            if within:
                best = min(within, key=lambda p: p.tfe)
                gain = (1 - row.tfe / best.tfe) * 100
                verdict = (
                    f"\n\nAt its No. {row.point} ({row.tfe:.3f} at {row.travel * 1e3:.2f} mm) the "
                    f"controlled {system} seat is {abs(gain):.1f} % "
                    + ("below" if gain > 0 else "above")
                    + f" the best fixed input at no more travel ({best.tfe:.3f} at "
                    f"{best.travel * 1e3:.2f} mm, "
                    + ", ".join(f"{k} {v:g}" for k, v in best.inputs.items())
                    + ")."
                )
        text += (
            f"\n### The {system} element with no controller\n\n"
            "Its input held fixed over the record (the hardware left alone; dotted in the "
            "figure), on the same exact model:\n\n"
            f"| fixed input (SI) | TFE | travel, mm | end-stop contacts |\n|---|---|---|---|\n"
            f"{rows}{verdict}\n"
        )
    return text


def idealisations_section(out: Path, design: Design) -> str:
    """The fronts with each idealisation put back (stored by ``workbench pareto
    --idealisations`` for this design), as markdown.

    Parameters
    ----------
    out : Path
        The output folder the idealisations were written to.
    design : Design
        The study (only idealisations of the same digest count).

    Returns
    -------
    str
        One ``###`` section per system, or empty when there are none.
    """
    text = ""
    for system, found in stored_variants(out, design).items():
        text += (
            f"\n### What each idealisation is worth ({system})\n\n"
            f"![idealisations](idealisations_{system}.png)\n\n"
            "The real loop's front beside the same design with one idealisation put back "
            "(`workbench pareto --idealisations`). For the softest point of each: what its "
            "own (idealised) model promises, and what the same gains give in the real loop "
            "(its status, TFE, least damping ratio and delay margin there):\n\n"
            "| variant | No. | k1, N/m | k2, N s/m | TFE, own model | travel, mm | "
            "in the real loop: status | TFE | ζ_min | delay margin, ms |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n"
        )
        for name, fr in found["fronts"].items():
            ok = [p for p in fr.points if p.status == "optimal"]
            if not ok:
                text += f"| {name} | – | | | no optimal point | | | | | |\n"
                continue
            p = ok[-1]
            real = found["in_real_loop"].get(name, {})
            tfe = real.get("tfe")
            text += (
                f"| {name} | {p.point} | {p.k1:.0f} | {p.k2:.0f} | {p.tfe:.3f} | "
                f"{p.travel * 1e3:.2f} | {real.get('status', '–')} | "
                f"{'–' if tfe is None else f'{tfe:.3f}'} | "
                f"{_num(real.get('damping_min'), 3)} | {_ms(real.get('delay_margin'))} |\n"
            )
    return text


def _sensor(spec: Any, unit: str) -> str:
    noise = f"noise {spec.noise_rms:g} {unit} rms" if spec.noise_rms > 0 else "no noise"
    if spec.antialias_hz is None:
        return noise + ", no anti-alias filter"
    return (
        noise + f", anti-alias Butterworth order {spec.antialias_order} at {spec.antialias_hz:g} Hz"
    )


def _verdict(comp: Any, design: Design) -> str:
    rows = comp.rows
    passive = rows["passive"]
    comp_cs, comp_ds = design.suspension.cs, design.suspension.ds  # what a front did not vary
    lines = []
    for name, r in rows.items():
        if name == "passive":
            continue
        gain = (1 - r.tfe / passive.tfe) * 100
        line = (
            f"- **{name}** (point No. {r.point}): TFE {r.tfe:.3f}, {gain:.0f} % below the "
            f"calibrated passive seat's {passive.tfe:.3f}, for {r.travel * 1e3:.1f} mm of "
            f"travel against {passive.travel * 1e3:.1f} mm."
        )
        b = comp.best_passive.get(name)
        if b is not None:
            g = (1 - r.tfe / b.tfe) * 100
            line += (
                f" Against the **best passive seat at the same travel** (c_s "
                f"{b.parameters.get('cs', comp_cs):.0f} N/m, d_s "
                f"{b.parameters.get('ds', comp_ds):.0f} N s/m: TFE {b.tfe:.3f} at "
                f"{b.travel * 1e3:.2f} mm) it is {abs(g):.1f} % "
                + ("lower" if g > 0 else "higher")
                + (
                    f"; over the fresh records, mean {r.tfe_mean:.3f} against {b.tfe_mean:.3f}."
                    if math.isfinite(r.tfe_mean) and math.isfinite(b.tfe_mean)
                    else "."
                )
            )
        lines.append(line)
    best = min(rows.values(), key=lambda r: r.tfe)
    lines.append(f"\nLowest weighted transmissibility: **{best.system}**.")
    return "\n".join(lines)
