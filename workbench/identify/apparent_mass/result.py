"""The outcome of a body fit (:class:`ApparentMassResult`): its table, report, figure
and files."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.body import BodyModel
from workbench.identify.apparent_mass.curve import MeasuredCurve
from workbench.identify.apparent_mass.model import _evaluate
from workbench.identify.apparent_mass.study import ApparentMassStudy
from workbench.jsonsafe import json_safe
from workbench.outputs import write_csv, write_figure, write_text

__all__ = ["ApparentMassResult", "ParameterFit"]


@dataclass(frozen=True)
class ParameterFit:
    """One fitted (or fixed) body parameter.

    Attributes
    ----------
    name
        Paper symbol without the axis suffix (``m2``, ``c12``, ``d2``, ...).
    value
        Fitted value (SI: kg, N/m, N s/m).
    unit
        Its SI unit.
    standard_error
        Gauss–Newton standard error (SI), None for a fixed parameter.
    free
        Whether it was fitted.
    nominal
        The body's value before the fit (the preset's).
    lower, upper
        Bounds of a free parameter (SI), else None.
    at_bound
        Whether the fitted value sits on a bound (its standard error then means little).
    """

    name: str
    value: float
    unit: str
    standard_error: float | None
    free: bool
    nominal: float
    lower: float | None
    upper: float | None
    at_bound: bool

    def to_json(self) -> dict[str, Any]:
        """Plain data."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class ApparentMassResult:
    """Outcome of a body fit to an apparent-mass or transmissibility curve.

    Attributes
    ----------
    study
        The study (resolved).
    status, converged
        Ipopt's return status of the chosen start, and whether it is a success.
    parameters
        Per body parameter: :class:`ParameterFit` (free and fixed), in the body's order.
    body
        The fitted body (a :class:`BodyModel`; name = the study's name).
    curve
        The measured curve (fitted frequencies only).
    model_response
        The fitted model's complex response at the measured frequencies.
    objective
        ½ ‖r‖² at the optimum (r: log-magnitude and weighted phase residuals).
    residual_sigma
        √(‖r‖²/(m − p)): the estimated noise level of one residual (Np or rad).
    rms_log_magnitude, rms_phase_rad
        Root mean square of the log-magnitude (Np ≈ relative) and phase (rad) errors.
    nrmse_magnitude, nrmse_phase
        NRMSE of |H| and of the phase (docs/science.md §5's definition).
    dof
        Residuals minus effective free parameters.
    condition_number
        Of the Jacobian in ln p (projected on the mass constraint, if any).
    identifiable
        Whether the condition number is below
        :data:`~workbench.identify.apparent_mass.IDENTIFIABLE_CONDITION`: if not,
        the curve leaves a combination of parameters undetermined (their standard errors
        are then huge, not hidden).
    null_direction
        The least determined direction in ln p (largest component 1; components under
        0.05 left out).
    iterations, elapsed_s
        Ipopt iterations of the chosen start; wall time of the whole fit (s).
    starts
        Per start: origin, initial and final objective, status, iterations.
    versions
        Software versions.
    """

    study: ApparentMassStudy
    status: str
    converged: bool
    parameters: tuple[ParameterFit, ...]
    body: BodyModel
    curve: MeasuredCurve
    model_response: np.ndarray = field(repr=False)
    objective: float = 0.0
    residual_sigma: float = 0.0
    rms_log_magnitude: float = 0.0
    rms_phase_rad: float = 0.0
    nrmse_magnitude: float = 0.0
    nrmse_phase: float = 0.0
    dof: int = 0
    condition_number: float = 0.0
    identifiable: bool = True
    null_direction: dict[str, float] = field(default_factory=dict)
    iterations: int = 0
    elapsed_s: float = 0.0
    starts: tuple[dict[str, Any], ...] = ()
    versions: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The study's name."""
        return self.study.name

    def value(self, name: str) -> float:
        """Fitted value of a parameter (SI).

        Parameters
        ----------
        name : str
            The parameter's paper symbol without the axis suffix (``m2``, ``c12``, ...).
        """
        return next(p.value for p in self.parameters if p.name == name)

    def standard_error(self, name: str) -> float | None:
        """Standard error of a parameter (SI), None if fixed.

        Parameters
        ----------
        name : str
            The parameter's paper symbol without the axis suffix (``m2``, ``c12``, ...).
        """
        return next(p.standard_error for p in self.parameters if p.name == name)

    def to_json(self) -> dict[str, Any]:
        """Plain data: status, parameters with standard errors, fit measures, study."""
        unit = "kg" if self.study.curve == "apparent_mass" else "1"
        return json_safe(
            {
                "study": self.study.name,
                "kind": "apparent_mass",
                "curve": self.study.curve,
                "mass": self.study.mass,
                "status": self.status,
                "converged": self.converged,
                "parameters": {p.name: p.value for p in self.parameters},
                "standard_errors": {p.name: p.standard_error for p in self.parameters},
                "units": {p.name: p.unit for p in self.parameters},
                "parameter_table": [p.to_json() for p in self.parameters],
                "body": _body_payload(self.body),
                "objective": self.objective,
                "residual": (
                    "complex log of model/measured: ln|H_model/H_meas| (Np) and "
                    f"{self.study.phase_weight:g} x phase difference (rad)"
                ),
                "residual_sigma": self.residual_sigma,
                "rms_log_magnitude": self.rms_log_magnitude,
                "rms_phase_rad": self.rms_phase_rad,
                "nrmse_magnitude": self.nrmse_magnitude,
                "nrmse_phase": self.nrmse_phase,
                "nrmse_definition": "||model - meas||_2 / ||meas - mean(meas)||_2 of |H| "
                f"({unit}) and of the phase (deg), over the fitted frequencies",
                "points": int(self.curve.frequency_hz.size),
                "frequency_range_hz": [
                    float(self.curve.frequency_hz[0]),
                    float(self.curve.frequency_hz[-1]),
                ],
                "dof": self.dof,
                "condition_number": self.condition_number,
                "identifiable": self.identifiable,
                "null_direction": dict(self.null_direction),
                "iterations": self.iterations,
                "elapsed_s": self.elapsed_s,
                "starts": list(self.starts),
                "spec": self.study.to_json(),
                "versions": self.versions,
            }
        )

    def to_frame(self) -> pd.DataFrame:
        """Per frequency: measured and model magnitude (kg or 1) and phase (deg)."""
        meas, model = self.curve.response, self.model_response
        dphi = np.angle(model / meas)
        return pd.DataFrame(
            {
                "frequency_hz": self.curve.frequency_hz,
                "magnitude_measured": np.abs(meas),
                "magnitude_model": np.abs(model),
                "phase_measured_deg": np.degrees(self.curve.phase_rad),
                "phase_model_deg": np.degrees(self.curve.phase_rad + dphi),
            }
        )

    def parameter_frame(self) -> pd.DataFrame:
        """Per parameter: name, value, unit, standard_error, free, nominal, bounds."""
        return pd.DataFrame([p.to_json() for p in self.parameters])

    def report(self) -> str:
        """A short Markdown report."""
        st = self.study
        what = (
            "apparent mass F/a_s [kg]"
            if st.curve == "apparent_mass"
            else f"transmissibility a_m{st.mass}/a_s [1]"
        )
        lines = [
            f"# Body fit: {st.name}",
            "",
            st.description,
            "",
            f"- curve: {what}, {self.curve.frequency_hz.size} points "
            f"{self.curve.frequency_hz[0]:.3g}–{self.curve.frequency_hz[-1]:.3g} Hz from "
            f"`{Path(self.curve.file).name}`",
            f"- body: {st.body_source} ({st.body.axis} axis, occupant "
            f"{st.body.occupant_mass} kg), rigid seat, anchors {st.anchors}, interface "
            f"{st.interface}",
            f"- Ipopt status: {self.status} (converged: {self.converged}), "
            f"{self.iterations} iterations, {len(self.starts)} starts, {self.elapsed_s:.1f} s",
            "- residual: complex log of model/measured (ln-magnitude in Np, phase in rad × "
            f"{st.phase_weight:g}), exact Jacobian, Gauss–Newton Hessian, log-parameters",
            f"- NRMSE magnitude {self.nrmse_magnitude:.4f}, phase {self.nrmse_phase:.4f}; rms "
            f"log-magnitude error {self.rms_log_magnitude:.4f} Np, rms phase error "
            f"{math.degrees(self.rms_phase_rad):.3f}° (residual σ {self.residual_sigma:.4f})",
        ]
        if st.fix_total_mass:
            lines.append(f"- total occupant mass fixed to the static mass {st.static_mass:g} kg")
        lines.append(
            f"- identifiability: condition number of the Jacobian in ln p "
            f"{self.condition_number:.3g}"
            + (
                " (every free parameter determined)"
                if self.identifiable
                else f": NOT IDENTIFIABLE, undetermined direction {self.null_direction}; fix "
                "the total mass or free fewer parameters (standard errors are meaningless)"
            )
        )
        lines += [
            "- standard errors: Gauss–Newton covariance s²(JᵀJ)⁻¹ in log-parameters, "
            f"s² = ‖r‖²/(m − p) with {self.dof} degrees of freedom; SE(p) = p·SE(ln p)",
            "",
            "| parameter | value | unit | std. error | nominal | bounds | |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in self.parameters:
            se = "–" if p.standard_error is None else f"{p.standard_error:.3g}"
            bd = "fixed" if not p.free else f"{p.lower:.4g} – {p.upper:.4g}"
            flag = "at bound" if p.at_bound else ""
            lines.append(
                f"| {p.name} | {p.value:.5g} | {p.unit} | {se} | {p.nominal:.5g} | {bd} | {flag} |"
            )
        lines += ["", "| start | origin | objective start | objective end | status |"]
        lines.append("|---|---|---|---|---|")
        for s in self.starts:
            lines.append(
                f"| {s['start']} | {s['origin']} | {s['objective_initial']:.4g} | "
                f"{s['objective_final']:.6g} | {s['status']} |"
            )
        lines += ["", "Figure: response.png (data vs fitted model, magnitude and phase).", ""]
        return "\n".join(lines)

    def write(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write summary.json, curve.csv, parameters.csv, response.png and report.md.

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
        write_csv(self.to_frame(), out / "curve.csv")
        write_csv(self.parameter_frame(), out / "parameters.csv")
        _plot_response(self, out / "response.png")
        write_text(out / "report.md", self.report())
        return out


def _plot_response(result: ApparentMassResult, path: Path) -> None:
    # matplotlib is heavy: imported only when a figure is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    st = result.study
    f = result.curve.frequency_hz
    fine = np.geomspace(f[0], f[-1], 400)
    model = _evaluate(result.body, fine, st.curve, st.mass, st.anchors, st.interface)
    # the model's phase continued from the measured one at the first point
    phase = np.unwrap(np.angle(model))
    phase += 2 * np.pi * np.round((result.curve.phase_rad[0] - phase[0]) / (2 * np.pi))
    ylabel = "apparent mass |M| [kg]" if st.curve == "apparent_mass" else f"|a_m{st.mass}/a_s| [1]"
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    a1.semilogx(f, result.curve.magnitude, "o", ms=3, color="0.45", label="data")
    a1.semilogx(fine, np.abs(model), color="C0", label="fitted model")
    a1.set_ylabel(ylabel)
    a1.legend(fontsize=8)
    a1.grid(True, which="both", lw=0.3)
    a2.semilogx(f, np.degrees(result.curve.phase_rad), "o", ms=3, color="0.45")
    a2.semilogx(fine, np.degrees(phase), color="C0")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    a2.grid(True, which="both", lw=0.3)
    a1.set_title(
        f"{st.name}: NRMSE magnitude {result.nrmse_magnitude:.3f}, phase {result.nrmse_phase:.3f}",
        fontsize=9,
    )
    fig.tight_layout()
    write_figure(fig, path, dpi=90)
    plt.close(fig)


def _body_payload(body: BodyModel) -> dict[str, Any]:
    return {
        "name": body.name,
        "axis": body.axis,
        "masses": [float(m) for m in body.masses],
        "mass_names": list(body.mass_names),
        "links": [
            {"a": lk.a, "c": lk.c, "d": lk.d}
            if lk.b is None
            else {"a": lk.a, "b": lk.b, "c": lk.c, "d": lk.d}
            for lk in body.links
        ],
        "occupant_mass": body.occupant_mass,
    }
