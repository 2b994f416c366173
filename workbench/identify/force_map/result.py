"""The result of a force-map study (:class:`ForceMapResult`): its tables, figures,
report and files."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.actuators.muscle import MuscleForceLaw, law_parameters
from workbench.outputs import write_csv, write_figure, write_text

__all__ = ["ForceMapResult"]


@dataclass(frozen=True)
class ForceMapResult:
    """Result of a force-map fit.

    Attributes
    ----------
    study
        Study name.
    study_file
        The study file.
    data_file
        The map file.
    model
        Force-law form.
    law
        The fitted law (coefficients SI, L0, r0, fitted contraction range).
    names, values, std_errors, units
        Coefficients: names, values (SI), Gauss–Newton standard errors, units.
    initial
        The convex starting coefficients (SI).
    status
        Ipopt's return status; ``converged`` whether it reports success.
    iterations
        Ipopt iterations.
    nrmse
        NRMSE over the measured points (docs/science.md §5), dimensionless.
    rmse, max_error
        RMS and largest absolute error over the measured points (N).
    points
        Measured vs modelled points (pressure Pa, length m, contraction, measured N,
        model N, residual N).
    holdout
        Leave-one-length-out check: per held-out length, points, RMSE (N), NRMSE.
    pair
        The muscle pair of the frequency response (settings, ε_mount, DC gain N/Pa,
        −3 dB bandwidth Hz).
    frequency
        Frequency response of the pair from Δp command to force: ``f_hz``, ``gain``
        (N/Pa), ``phase_deg``.
    versions
        Versions of the solvers used.
    """

    study: str
    study_file: str
    data_file: str
    model: str
    law: MuscleForceLaw
    names: tuple[str, ...]
    values: tuple[float, ...]
    std_errors: tuple[float, ...]
    units: tuple[str, ...]
    initial: tuple[float, ...]
    status: str
    converged: bool
    iterations: int
    nrmse: float
    rmse: float
    max_error: float
    points: pd.DataFrame
    holdout: tuple[dict[str, float], ...]
    pair: dict[str, float]
    frequency: dict[str, np.ndarray]
    versions: dict[str, str]

    @property
    def parameters(self) -> dict[str, float]:
        """Fitted coefficients by name (SI)."""
        return dict(zip(self.names, self.values, strict=True))

    def to_frame(self) -> pd.DataFrame:
        """Coefficients as a table: name, value, std_error, unit, lower, upper, start."""
        params = law_parameters(self.model)
        return pd.DataFrame(
            {
                "name": self.names,
                "value": self.values,
                "std_error": self.std_errors,
                "unit": self.units,
                "lower": [q.lower for q in params],
                "upper": [q.upper for q in params],
                "start": self.initial,
            }
        )

    def to_json(self) -> dict[str, Any]:
        """Plain-data summary (JSON-serialisable; lengths m, forces N, pressures Pa)."""
        return {
            "study": self.study,
            "study_file": self.study_file,
            "kind": "force_map",
            "model": self.model,
            "status": self.status,
            "converged": self.converged,
            "iterations": self.iterations,
            "parameters": self.parameters,
            "std_errors": dict(zip(self.names, map(_finite_or_none, self.std_errors), strict=True)),
            "units": dict(zip(self.names, self.units, strict=True)),
            "records": [
                {
                    "file": Path(self.data_file).name,
                    "role": "fit",
                    "nrmse": self.nrmse,
                    "rmse": self.rmse,
                    "max_error": self.max_error,
                    "points": int(len(self.points)),
                }
            ],
            "nrmse": self.nrmse,
            "holdout": [dict(h) for h in self.holdout],
            "law": self.law.to_dict(),
            "pair": dict(self.pair),
            "versions": dict(self.versions),
        }

    def write(self, out_dir: str | Path) -> Path:
        """Write summary.json, parameters.csv, points.csv, figures and report.md.

        Parameters
        ----------
        out_dir
            Output folder (created).

        Returns
        -------
        Path
            The folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_text(
            out / "summary.json", json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n"
        )
        write_csv(self.to_frame(), out / "parameters.csv")
        write_csv(self.points, out / "points.csv")
        write_csv(pd.DataFrame(self.frequency), out / "pair_frequency_response.csv")
        write_figure(self._figure_map(), out / "force_map.png", dpi=120)
        write_figure(self._figure_frequency(), out / "pair_frequency_response.png", dpi=120)
        write_text(out / "report.md", self._report())
        return out

    # -- figures and report ------------------------------------------------------------------
    def _figure_map(self) -> Any:
        # matplotlib is heavy: imported only when a figure is drawn
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure

        fig = Figure(figsize=(9, 4.2), layout="constrained")
        ax, axr = fig.subplots(1, 2, width_ratios=[3, 2])
        pts = self.points
        norm = Normalize(pts["pressure_Pa"].min() / 1e3, pts["pressure_Pa"].max() / 1e3)
        cmap = colormaps["viridis"]
        lo, hi = self.law.contraction_range
        eps = np.linspace(lo, hi, 200)
        for p in np.unique(pts["pressure_Pa"]):
            color = cmap(norm(p / 1e3))
            sel = pts[pts["pressure_Pa"] == p]
            ax.plot(sel["contraction"], sel["measured_N"], "o", color=color, ms=4)
            ax.plot(eps, self.law.evaluate(p, eps), "-", color=color, lw=1)
        ax.set_xlabel("contraction ε = 1 − L/L0 (model drawn over the fitted range)")
        ax.set_ylabel("force (N)")
        ax.set_title(
            f"{Path(self.data_file).name}: measured (dots), {self.model} (lines)", fontsize=9
        )
        ax.set_ylim(bottom=0)
        fig.colorbar(ScalarMappable(norm, cmap), ax=ax, label="gauge pressure (kPa)")
        sc = axr.scatter(
            pts["pressure_Pa"] / 1e3, pts["residual_N"], c=pts["contraction"], s=12, cmap="plasma"
        )
        fig.colorbar(sc, ax=axr, label="contraction ε")
        axr.axhline(0, color="k", lw=0.8)
        axr.set_xlabel("gauge pressure (kPa)")
        axr.set_ylabel("model − measured (N)")
        axr.set_title(f"NRMSE {self.nrmse:.4f}, RMSE {self.rmse:.1f} N", fontsize=9)
        return fig

    def _figure_frequency(self) -> Any:
        # matplotlib is heavy: imported only when a figure is drawn
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6, 5), layout="constrained")
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        f = self.frequency["f_hz"]
        g = self.frequency["gain"] * 1e3  # N/kPa
        fb = self.pair["bandwidth_hz"]
        ax1.loglog(f, g)
        ax1.axvline(fb, color="C3", ls="--", label=f"half-power (−3 dB) bandwidth {fb:.2f} Hz")
        ax1.axhline(g[0] / math.sqrt(2), color="0.6", lw=0.8)
        ax1.set_ylabel("|F / Δp_c| (N/kPa)")
        ax1.legend(fontsize=8)
        ax1.set_title(
            f"muscle pair: τ = {self.pair['tau'] * 1e3:.0f} ms, "
            f"p0 = {self.pair['p0'] / 1e3:.0f} kPa, x = 0",
            fontsize=9,
        )
        ax2.semilogx(f, self.frequency["phase_deg"])
        ax2.axvline(fb, color="C3", ls="--")
        ax2.set_ylabel("phase (deg)")
        ax2.set_xlabel("frequency (Hz)")
        return fig

    def _report(self) -> str:
        lines = [
            f"# Force-map fit: {self.study}",
            "",
            f"- study: `{self.study_file}`",
            f"- data: `{Path(self.data_file).name}` ({len(self.points)} measured points; "
            "zeros left out as missing)",
            f"- model: `{self.model}` (workbench.actuators.muscle), L0 = {self.law.rest_length} m"
            + (f", r0 = {self.law.inner_radius} m" if self.law.inner_radius else ""),
            f"- solver: Ipopt, status `{self.status}`, {self.iterations} iterations, "
            f"start from the convex cvxpy fit",
            f"- NRMSE over the measured points: **{self.nrmse:.4f}** (docs/science.md §5); "
            f"RMSE {self.rmse:.2f} N, largest error {self.max_error:.2f} N",
            "",
            "## Coefficients (standard errors from the Gauss–Newton covariance)",
            "",
            "| name | value | std. error | unit |",
            "|---|---|---|---|",
        ]
        for n, v, s, u in zip(self.names, self.values, self.std_errors, self.units, strict=True):
            lines.append(f"| {n} | {v:.6g} | {s:.3g} | {u} |")
        lines += [
            "",
            "## Leave-one-length-out check",
            "",
            "Refit without one measured length, predict it.",
            "",
            "| length (m) | ε | points | RMSE (N) | NRMSE | refit converged |",
            "|---|---|---|---|---|---|",
        ]
        for h in self.holdout:
            nr = "–" if h["nrmse"] is None else f"{h['nrmse']:.3f}"
            lines.append(
                f"| {h['length']:.3f} | {h['contraction']:.4f} | {h['points']} | "
                f"{h['rmse']:.2f} | {nr} | {'yes' if h['converged'] else 'no'} |"
            )
        if not all(h["converged"] for h in self.holdout):
            lines += [
                "",
                "A refit that did not converge lost the points that determine a coefficient "
                "(for the Tondu–Lopez law, the lengths that fix the threshold term f0, fe, "
                "ε_e: the solver then runs along a valley); its prediction of the held-out "
                "length is still reported.",
            ]
        pr = self.pair
        lines += [
            "",
            "## Muscle pair (paper Fig. 6)",
            "",
            f"Two muscles against each other at ε_mount = {pr['eps_mount']:.4f} "
            f"(L_mount = {pr['mount_length']:.4f} m), bias p0 = {pr['p0'] / 1e3:.0f} kPa, "
            f"p_max = {pr['max_pressure'] / 1e3:.0f} kPa, τ = {pr['tau'] * 1e3:.1f} ms.",
            f"From the co-contraction command Δp to the force at x = 0: DC gain "
            f"{pr['dc_gain'] * 1e3:.3f} N/kPa, −3 dB bandwidth **{pr['bandwidth_hz']:.3f} Hz** "
            f"(first-order lag, 1/(2πτ) = {1 / (2 * math.pi * pr['tau']):.3f} Hz). "
            f"Force range at x = 0: {pr['force_min']:.0f} … {pr['force_max']:.0f} N.",
            "",
            "![force map](force_map.png)",
            "",
            "![pair frequency response](pair_frequency_response.png)",
            "",
            "Files: `summary.json`, `parameters.csv`, `points.csv`, `pair_frequency_response.csv`.",
            "",
            "Versions: " + ", ".join(f"{k} {v}" for k, v in self.versions.items()),
            "",
        ]
        return "\n".join(lines)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _versions() -> dict[str, str]:
    import cvxpy  # heavy: imported only once a fit is done

    return {"casadi": ca.__version__, "cvxpy": cvxpy.__version__, "numpy": np.__version__}
