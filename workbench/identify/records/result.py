"""Results of a record fit: per-record fit quality, the identification result, its
tables, figures and report."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.actuators.mr_damper import (
    FrequencyResponse,
)
from workbench.jsonsafe import json_safe
from workbench.outputs import write_csv, write_figure, write_text


# -- results -----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RecordFit:
    """Fit quality on one record.

    Attributes
    ----------
    file, role, current
        As in the study (current in A).
    nrmse
        NRMSE of the fitted model (docs/science.md §5) over the evaluated samples.
    nrmse_reference
        NRMSE of the published UTFSM fit on the same samples, by the same code, driven
        by the records as given (the v column where there is one, as the fit was
        published: 0.117 on average over the 20 records); None without a reference.
    nrmse_reference_same_input
        The same, driven by exactly the model's input (differs from ``nrmse_reference``
        only with ``velocity = "central"``).
    samples, duration_s, substeps
        Evaluated samples, record length (s), RK4 sub-steps per sample.
    t, x, v, force, model, reference
        Time (s), stroke (m), velocity (m/s), measured, modelled and reference force (N)
        over the whole record (for figures; not in JSON).
    u
        The record's time-varying input (SI) when it has one, else None (not in JSON;
        ``input_range`` gives its extremes).
    signals
        How the raw-signal path read the record (:attr:`MeasuredRecord.signals`: rates,
        time column, resampling, clipped input samples), None on the plain path.
    """

    file: str
    role: str
    current: float
    nrmse: float
    nrmse_reference: float | None
    nrmse_reference_same_input: float | None
    samples: int
    duration_s: float
    substeps: int
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    model: np.ndarray = field(repr=False)
    reference: np.ndarray | None = field(repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    signals: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (no arrays)."""
        return {
            "file": self.file,
            "role": self.role,
            "current": self.current,
            "nrmse": self.nrmse,
            "nrmse_reference": self.nrmse_reference,
            "nrmse_reference_same_input": self.nrmse_reference_same_input,
            "samples": self.samples,
            "duration_s": self.duration_s,
            "substeps": self.substeps,
            "input": "constant" if self.u is None else "signal",
            "input_range": None
            if self.u is None
            else [float(np.min(self.u)), float(np.max(self.u))],
            "signals": self.signals,
        }


def _mean(values: Sequence[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


#: A free parameter is "at a bound" when it ends within this fraction of its bound
#: interval's width (upper − lower) of either bound, or beyond it (Ipopt may end a hair
#: outside: it relaxes bounds by 1e-8 relative). An interior-point solution pushed onto a
#: bound ends about 1e-8 of the width away from it; 1e-5 also catches a weakly active
#: bound, whose distance is the final barrier parameter over a small multiplier.
AT_BOUND_RTOL = 1e-5

#: The rules of the flags, as the result's JSON states them.
FLAG_RULES = {
    "at_bound": f"a free parameter within {AT_BOUND_RTOL:g} x (upper - lower) of a bound, or "
    "beyond it",
    "poorly_determined": "a free parameter whose standard error is larger than |value| "
    "(a missing or NaN standard error does not count)",
}


def bound_side(value: float, lower: float, upper: float, rtol: float = AT_BOUND_RTOL) -> str | None:
    """Which bound a value ends on: ``"lower"``, ``"upper"`` or None (inside).

    Parameters
    ----------
    value : float
        The fitted value (SI).
    lower, upper : float
        Its bounds (SI); an infinite width falls back to ``rtol`` × max(1, |bound|).
    rtol : float
        Tolerance, relative to the width ``upper − lower`` (default :data:`AT_BOUND_RTOL`).

    Returns
    -------
    str or None
    """
    width = upper - lower
    for side, bound, gap in (("lower", lower, value - lower), ("upper", upper, upper - value)):
        if not math.isfinite(bound):
            continue
        tol = rtol * (width if math.isfinite(width) else max(1.0, abs(bound)))
        if gap <= tol:
            return side
    return None


def poorly_determined(value: float, standard_error: float | None) -> bool:
    """Whether a standard error is larger than its value in size (None or NaN: False).

    Parameters
    ----------
    value : float
        The fitted value (SI).
    standard_error : float or None
        Its standard error (same unit), None when there is none.
    """
    if standard_error is None or math.isnan(standard_error):
        return False
    return bool(standard_error > abs(value))


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """Outcome of a record-based identification.

    Attributes
    ----------
    study
        Study name (file stem); ``study_path`` its file.
    model, model_options
        Model name and constructor options.
    status, converged
        Ipopt's return status of the final run, and whether it is a success
        (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``).
    parameters
        Name → value (SI), all parameters (free and fixed).
    standard_errors
        Name → standard error (SI) of the free parameters (None for fixed ones).
    units
        Name → SI unit.
    fixed
        Names of the fixed parameters.
    records
        Per record: :class:`RecordFit`.
    objective
        ½ Σ NRMSE² over the fit records at the optimum.
    iterations
        Ipopt iterations of the final run (after screening).
    elapsed_s
        Wall time of the fit (s).
    starts
        Per start: origin, initial and screened objective, status.
    integrator
        Scheme, sub-steps, κ_max, stability factor, step-halving change of NRMSE.
    reference
        The reference fit the study names (key, name, label, source, model, parameters),
        or None when it names none.
    frequency_response
        The fitted element's input → force response (paper Fig. 6), or None.
    warmup
        Seconds left out of every measure.
    spec
        The resolved study specification and versions.
    bounds
        Name → (lower, upper) (SI) of every free parameter, as the fit held them (the
        model's bounds unless the study's ``bounds`` sets them).

    Flags (properties, from ``bounds`` and ``standard_errors``): :attr:`at_bound`,
    :attr:`poorly_determined` and the :attr:`fit_status` that counts them.
    """

    study: str
    study_path: str
    model: str
    model_options: dict[str, Any]
    status: str
    converged: bool
    parameters: dict[str, float]
    standard_errors: dict[str, float | None]
    units: dict[str, str]
    fixed: tuple[str, ...]
    records: tuple[RecordFit, ...]
    objective: float
    iterations: int
    elapsed_s: float
    starts: tuple[dict[str, Any], ...]
    integrator: dict[str, Any]
    reference: dict[str, Any] | None
    frequency_response: FrequencyResponse | None
    warmup: float
    spec: dict[str, Any]
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)

    def bound_side(self, name: str) -> str | None:
        """The bound a free parameter ended on (:func:`bound_side`), None inside or fixed.

        Parameters
        ----------
        name
            A parameter name.
        """
        if name not in self.bounds or name in self.fixed:
            return None
        return bound_side(self.parameters[name], *self.bounds[name])

    @property
    def at_bound(self) -> list[str]:
        """Names of the free parameters that ended on a bound (:data:`AT_BOUND_RTOL`)."""
        return [n for n in self.parameters if self.bound_side(n) is not None]

    @property
    def poorly_determined(self) -> list[str]:
        """Names of the free parameters whose standard error is larger than |value|."""
        return [
            n
            for n, v in self.parameters.items()
            if n not in self.fixed and poorly_determined(v, self.standard_errors.get(n))
        ]

    @property
    def fit_status(self) -> str:
        """``converged`` or ``not converged``, then what is flagged, e.g. ``converged, 2
        parameters at a bound, 1 poorly determined`` (Ipopt's own words: :attr:`status`)."""
        parts = ["converged" if self.converged else "not converged"]
        n_bound, n_poor = len(self.at_bound), len(self.poorly_determined)
        if n_bound:
            parts.append(f"{n_bound} parameter{'s' if n_bound != 1 else ''} at a bound")
        if n_poor:
            parts.append(f"{n_poor} poorly determined")
        return ", ".join(parts)

    def flag_lines(self) -> list[str]:
        """One line per kind of flag, naming the parameters (empty when none)."""
        lines = []
        if self.at_bound:
            items = []
            for n in self.at_bound:
                side = self.bound_side(n)
                bound = self.bounds[n][0 if side == "lower" else 1]
                items.append(
                    f"{n} = {self.parameters[n]:.6g} {self.units.get(n, '')} ({side} bound "
                    f"{bound:.6g})".replace("  ", " ")
                )
            lines.append("at a bound: " + ", ".join(items))
        if self.poorly_determined:
            items = [
                f"{n} = {self.parameters[n]:.4g} ± {self.standard_errors[n]:.3g} "
                f"{self.units.get(n, '')}".rstrip()
                for n in self.poorly_determined
            ]
            lines.append("poorly determined (standard error > |value|): " + ", ".join(items))
        return lines

    def mean_nrmse(self, role: str | None = None) -> float | None:
        """Mean NRMSE of the fitted model over the records of a role (None: all).

        Parameters
        ----------
        role
            ``"fit"`` or ``"validate"``; None: all records.
        """
        return _mean([r.nrmse for r in self.records if role in (None, r.role)])

    def reference_mean_nrmse(self, role: str | None = None) -> float | None:
        """Mean NRMSE of the published fit over the records of a role (None: all).

        Parameters
        ----------
        role
            ``"fit"`` or ``"validate"``; None: all records.
        """
        return _mean([r.nrmse_reference for r in self.records if role in (None, r.role)])

    def reference_mean_nrmse_same_input(self, role: str | None = None) -> float | None:
        """Mean NRMSE of the published fit driven by the model's own input.

        Parameters
        ----------
        role
            ``"fit"`` or ``"validate"``; None: all records.
        """
        return _mean([r.nrmse_reference_same_input for r in self.records if role in (None, r.role)])

    def to_json(self) -> dict[str, Any]:
        """Plain data: model, status, parameters, records, mean NRMSE and reference."""
        by_role = {role: self.mean_nrmse(role) for role in ("fit", "validate")}
        ref_by_role = {role: self.reference_mean_nrmse(role) for role in ("fit", "validate")}
        return json_safe(
            {
                "study": self.study,
                "study_path": self.study_path,
                "model": self.model,
                "model_options": self.model_options,
                "status": self.status,
                "converged": self.converged,
                "fit_status": self.fit_status,
                "at_bound": self.at_bound,
                "poorly_determined": self.poorly_determined,
                "flag_rules": dict(FLAG_RULES),
                "parameters": dict(self.parameters),
                "standard_errors": dict(self.standard_errors),
                "units": dict(self.units),
                "fixed": list(self.fixed),
                "bounds": {n: list(b) for n, b in self.bounds.items()},
                "records": [r.to_json() for r in self.records],
                "mean_nrmse": self.mean_nrmse(),
                "mean_nrmse_by_role": by_role,
                "reference_mean_nrmse": self.reference_mean_nrmse(),
                "reference_mean_nrmse_by_role": ref_by_role,
                "reference_mean_nrmse_same_input": self.reference_mean_nrmse_same_input(),
                "reference_mean_nrmse_same_input_by_role": {
                    role: self.reference_mean_nrmse_same_input(role) for role in ("fit", "validate")
                },
                "velocity": self.spec.get("study", {}).get("velocity"),
                "objective": self.objective,
                "iterations": self.iterations,
                "elapsed_s": self.elapsed_s,
                "starts": list(self.starts),
                "integrator": self.integrator,
                "reference": self.reference,
                "frequency_response": (
                    self.frequency_response.to_json() if self.frequency_response else None
                ),
                "warmup_s": self.warmup,
                "spec": self.spec,
            }
        )

    def to_frame(self) -> pd.DataFrame:
        """Per-record table: file, role, current, nrmse, nrmse_reference, samples, ...,
        and on the raw-signal path the record's rate (Hz) and clipped input samples."""
        rows = []
        for r in self.records:
            row = r.to_json()
            info = row.pop("signals") or {}
            row["rate_hz"] = info.get("rate_hz")
            row["u_clipped_samples"] = info.get("u_clipped_samples")
            rows.append(row)
        return pd.DataFrame(rows)

    def parameter_frame(self) -> pd.DataFrame:
        """Per-parameter table: name, value, unit, standard_error, fixed, reference,
        lower, upper (the free parameters' bounds), at_bound (``lower``/``upper``/empty)
        and poorly_determined."""
        ref = (self.reference or {}).get("parameters", {})
        return pd.DataFrame(
            [
                {
                    "name": n,
                    "value": v,
                    "unit": self.units.get(n, ""),
                    "standard_error": self.standard_errors.get(n),
                    "fixed": n in self.fixed,
                    "reference": ref.get(n) if self.model == "bouc_wen_modified" else None,
                    "lower": self.bounds.get(n, (None, None))[0],
                    "upper": self.bounds.get(n, (None, None))[1],
                    "at_bound": self.bound_side(n) or "",
                    "poorly_determined": n in self.poorly_determined,
                }
                for n, v in self.parameters.items()
            ]
        )

    def write(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write summary.json, records.csv, parameters.csv, figures and report.md.

        Parameters
        ----------
        out_dir
            Folder (created if missing).

        Returns
        -------
        Path
            The folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "summary.json", json.dumps(self.to_json(), indent=2) + "\n")
        write_csv(self.to_frame(), out / "records.csv")
        write_csv(self.parameter_frame(), out / "parameters.csv")
        _plot_loops(self, out / "force_loops.png")
        if self.frequency_response is not None:
            _plot_frequency_response(self.frequency_response, out / "frequency_response.png")
        write_text(out / "report.md", _report(self))
        return out


#: The files :meth:`IdentificationResult.write` writes into its folder.
RESULT_FILES = (
    "summary.json",
    "records.csv",
    "parameters.csv",
    "force_loops.png",
    "frequency_response.png",
    "report.md",
)


def set_aside_earlier_results(
    out_dir: str | os.PathLike[str], names: Sequence[str] = RESULT_FILES
) -> Path | None:
    """Move the result files of an earlier fit (``names``) out of ``out_dir``
    into ``out_dir/earlier-<UTC time of its summary.json>/``, so that a folder reused by a
    run that stops after its checkpoint never shows another run's summary beside it.
    Nothing is deleted.

    Parameters
    ----------
    out_dir
        The output folder of a record fit.
    names
        The file names of a fit's results (default :data:`RESULT_FILES`).

    Returns
    -------
    Path or None
        The folder the earlier files went to, or None when there were none.
    """
    out = Path(out_dir)
    found = [out / name for name in names if (out / name).is_file()]
    if not found:
        return None
    stamp_of = out / "summary.json" if (out / "summary.json").is_file() else found[0]
    stamp = datetime.fromtimestamp(stamp_of.stat().st_mtime, UTC)
    target = out / f"earlier-{stamp:%Y%m%dT%H%M%SZ}"
    k = 1
    while target.exists():
        k += 1
        target = out / f"earlier-{stamp:%Y%m%dT%H%M%SZ}-{k}"
    target.mkdir()
    for path in found:
        path.rename(target / path.name)
    return target


#: Most samples of one record drawn in a figure; longer records are drawn decimated, so
#: that the figures of a long record take a bounded time.
FIGURE_SAMPLES = 20_000


def figure_stride(samples: int) -> int:
    """Every how many samples a figure draws a record of ``samples`` samples.

    Parameters
    ----------
    samples
        Samples of the record.

    Returns
    -------
    int
        1 up to :data:`FIGURE_SAMPLES` samples, else the least stride that keeps at
        most that many.
    """
    return max(1, math.ceil(samples / FIGURE_SAMPLES))


def _plot_loops(result: IdentificationResult, path: Path) -> None:
    import matplotlib  # heavy third-party library, imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = list(result.records)
    ref_label = (result.reference or {}).get("label", "reference")
    n = len(recs)
    ncol = min(5, n)
    nrow_groups = math.ceil(n / ncol)
    fig, axes = plt.subplots(
        2 * nrow_groups, ncol, figsize=(3.2 * ncol, 2.6 * 2 * nrow_groups), squeeze=False
    )
    for k, rec in enumerate(recs):
        row, col = 2 * (k // ncol), k % ncol
        for off, (xs, label) in enumerate(
            ((rec.x * 1e3, "stroke x [mm]"), (rec.v * 1e3, "velocity v [mm/s]"))
        ):
            ax = axes[row + off][col]
            every = figure_stride(len(xs))  # long records: a bounded number of points
            ax.plot(xs[::every], rec.force[::every], color="0.6", lw=0.8, label="measured")
            ax.plot(xs[::every], rec.model[::every], color="C0", lw=0.8, label="model")
            if rec.reference is not None:
                ax.plot(
                    xs[::every],
                    rec.reference[::every],
                    color="C3",
                    lw=0.6,
                    ls="--",
                    label=ref_label,
                )
            ax.set_xlabel(label, fontsize=7)
            ax.set_ylabel("force F [N]", fontsize=7)
            ax.tick_params(labelsize=6)
            if off == 0:
                ax.set_title(f"{rec.file} ({rec.role}) NRMSE {rec.nrmse:.3f}", fontsize=7)
    for k in range(n, nrow_groups * ncol):
        row, col = 2 * (k // ncol), k % ncol
        axes[row][col].axis("off")
        axes[row + 1][col].axis("off")
    axes[0][0].legend(fontsize=6)
    fig.suptitle(f"{result.study}: {result.model}, measured vs modelled force", fontsize=10)
    fig.tight_layout()
    write_figure(fig, path, dpi=90)
    plt.close(fig)


def _plot_frequency_response(fr: FrequencyResponse, path: Path) -> None:
    import matplotlib  # heavy third-party library, imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    if np.any(np.asarray(fr.magnitude) > 0):
        a1.loglog(fr.frequencies_hz, fr.magnitude)
    else:  # an input with no effect on the force (e.g. its laws at a bound): nothing to log
        a1.semilogx(fr.frequencies_hz, fr.magnitude)
    if fr.bandwidth_hz:
        a1.axvline(fr.bandwidth_hz, color="C3", ls="--", label=f"-3 dB: {fr.bandwidth_hz:.1f} Hz")
        a1.legend(fontsize=8)
    a1.set_ylabel(f"|dF/du| [N/{fr.working_point['input_unit']}]")
    a2.semilogx(fr.frequencies_hz, fr.phase_deg)
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    wp = fr.working_point
    a1.set_title(
        f"{fr.element}: input to force at {wp['bias']:g} {wp['input_unit']}, "
        f"v = {wp['velocity_m_s'] * 1e3:g} mm/s",
        fontsize=9,
    )
    fig.tight_layout()
    write_figure(fig, path, dpi=90)
    plt.close(fig)


def _signals_lines(study: dict[str, Any]) -> list[str]:
    """Report lines on how raw record files were read (raw-signal path only)."""
    sig = study.get("signals")
    if not sig:
        return []
    vf = sig.get("velocity_filter")
    split = sig.get("split")
    header = {True: "a header row", False: "no header"}.get(sig["header"], "header detected")
    rate = (
        "from each file's time column"
        if sig["sample_rate_hz"] is None
        else f"sample_rate {sig['sample_rate_hz']:g} Hz where a file has no usable time column"
    )
    if sig["sample_rates_hz"]:
        rate += f"; per signal {sig['sample_rates_hz']} Hz"
    lines = [
        f"- signals: format {sig['format']}, delimiter {sig['delimiter']}, {header}; columns "
        f"{sig['columns']} (name in file → quantity); units {study.get('units')}",
        f"- rates: {rate}; resampled to "
        + (
            f"{sig['resample_hz']:g} Hz ({sig['resample_method']})"
            if sig["resample_hz"]
            else "– (as recorded)"
        ),
        f"- velocity: {study.get('velocity')}"
        + (f", {vf['description']}" if vf and study.get("velocity") == "derived" else ""),
        f"- trim: {sig['trim_s'] if sig['trim_s'] else '–'} s; split: "
        + (
            "–"
            if not split
            else f"first {split['fraction']:g} of each record fitted, the rest validates"
            if "fraction" in split
            else f"first {split['time_s']:g} s of each record fitted, the rest validates"
        ),
    ]
    own = [r["file"] for r in study.get("records", []) if "signals" in r]
    if own:
        lines.append(f"- records with their own signals keys: {', '.join(sorted(set(own)))}")
    return lines


def _fmt4(v: float | None) -> str:
    return "–" if v is None else f"{v:.4f}"


def _report(result: IdentificationResult) -> str:
    """The Markdown report: how the fit went, its flags, the records and parameters."""
    velocity = result.spec.get("study", {}).get("velocity", "column")
    same = velocity != "column"
    ref = result.reference
    both = (
        f"; the {ref.get('label', 'reference')} is shown both on the records as given and on "
        "this same input"
        if ref is not None
        else ""
    )
    lines = [
        f"# Identification: {result.study}",
        "",
        f"- model: `{result.model}` {json.dumps(result.model_options)}",
        f"- Ipopt status: {result.status} (converged: {result.converged}), "
        f"{result.iterations} iterations after screening, {result.elapsed_s:.1f} s",
        f"- fit status: **{result.fit_status}**",
        *[f"- {line}" for line in result.flag_lines()],
        f"- velocity input: {velocity}"
        + (
            " (as given in the records)"
            if not same
            else f" (derived from the stroke, see signals below{both})"
            if velocity == "derived"
            else f" (central differences of the stroke{both})"
        ),
    ]
    lines += _signals_lines(result.spec.get("study", {}))
    for r in result.records:
        if r.signals:
            clipped = r.signals.get("u_clipped_samples")
            lines.append(
                f"- {r.file}: {r.signals.get('rate_hz', float('nan')):g} Hz, time: "
                f"{r.signals.get('time')}"
                + ("" if not clipped else f"; input clipped to its range at {clipped} samples")
            )
    lines += _nrmse_lines(result, same)
    lines += [
        f"- NRMSE = ‖F_model − F_meas‖₂/‖F_meas − mean‖₂ (docs/science.md §5), warm-up "
        f"{result.warmup:g} s excluded; states start at y(0) = x(0), z(0) = 0.",
        f"- integrator: {result.integrator.get('scheme')}; step halving changes NRMSE by at "
        f"most {result.integrator.get('step_halving_max_change', float('nan')):.2g}",
    ]
    lines += _bounds_lines(result)
    if result.frequency_response is not None:
        fr = result.frequency_response
        bw = "beyond the grid" if fr.bandwidth_hz is None else f"{fr.bandwidth_hz:.1f} Hz"
        lines.append(
            f"- input → force response at {fr.working_point['bias']:g} A, "
            f"{fr.working_point['velocity_m_s'] * 1e3:g} mm/s: −3 dB bandwidth {bw}"
            + (
                ""
                if result.model_options.get("coil_lag")
                else " (no coil lag: constant-current records do not identify one)"
            )
        )
    lines += _report_tables(result, same)
    lines += ["", "Figures: force_loops.png, frequency_response.png.", ""]
    return "\n".join(lines)


def _nrmse_lines(result: IdentificationResult, same: bool) -> list[str]:
    """The report's mean NRMSE by role, with the reference's when the study names one."""
    ref = result.reference
    lines = []
    for role, label in (
        ("fit", "fit records"),
        ("validate", "validation records"),
        (None, "all records"),
    ):
        text = f"- {label}: mean NRMSE {_fmt4(result.mean_nrmse(role))}"
        if ref is not None:
            text += f" ({ref.get('label', 'reference')} {_fmt4(result.reference_mean_nrmse(role))}"
            if same:
                text += f"; on the same input {_fmt4(result.reference_mean_nrmse_same_input(role))}"
            text += ")"
        lines.append(text)
    if ref is None:
        lines.append("- reference: none (the study names no reference fit)")
    else:
        lines.append(f"- reference `{ref.get('key')}`: {ref.get('source', ref.get('name'))}")
    return lines


def _bounds_lines(result: IdentificationResult) -> list[str]:
    """The report's lines on the bounds and the rules of the flags."""
    own = sorted(result.spec.get("study", {}).get("options", {}).get("bounds", {}))
    return [
        "- bounds of the free parameters (table below): the model's own (docs/models.md)"
        + (f", except {', '.join(own)} from the study's `bounds`" if own else ""),
        f"- flags: at a bound = within {AT_BOUND_RTOL:g} of the bounds' width of a bound; "
        "poorly determined = standard error larger than |value|",
    ]


def _report_tables(result: IdentificationResult, same: bool) -> list[str]:
    """The report's per-record and per-parameter tables (markdown lines)."""

    def num(v: float | None, spec: str) -> str:
        return "–" if v is None else format(v, spec)

    ref = result.reference
    label = None if ref is None else ref.get("label", "reference")
    head = "| record | role | current [A] | NRMSE |"
    rule = "|---|---|---|---|"
    if label is not None:
        head += f" {label} |"
        rule += "---|"
        if same:
            head += f" {label}, same input |"
            rule += "---|"
    lines: list[str] = ["", head, rule]
    for r in result.records:
        cur = f"{r.current:g}" if r.u is None else f"u(t): {np.min(r.u):g}–{np.max(r.u):g}"
        row = f"| {r.file} | {r.role} | {cur} | {r.nrmse:.4f} |"
        if label is not None:
            row += f" {_fmt4(r.nrmse_reference)} |"
            if same:
                row += f" {_fmt4(r.nrmse_reference_same_input)} |"
        lines.append(row)
    lines += [
        "",
        "| parameter | value | unit | std. error | lower | upper | fixed | flag |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n, v in result.parameters.items():
        lo, hi = result.bounds.get(n, (None, None))
        flags = []
        if result.bound_side(n):
            flags.append(f"at {result.bound_side(n)} bound")
        if n in result.poorly_determined:
            flags.append("poorly determined")
        lines.append(
            f"| {n} | {v:.6g} | {result.units.get(n, '')} | "
            f"{num(result.standard_errors.get(n), '.3g')} | {num(lo, '.6g')} | "
            f"{num(hi, '.6g')} | {'yes' if n in result.fixed else ''} | {', '.join(flags)} |"
        )
    return lines
