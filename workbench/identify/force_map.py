"""Fit a muscle force law to a measured static force map (docs/science.md §5).

A force-map study is a TOML file (keys below; any other key is refused)::

    kind = "force_map"
    name = "dmsp20_muscle"           # optional; default: the file's stem
    model = "tondu_lopez"            # or "polynomial" (workbench.actuators.muscle)
    data_root = "../../shared/data/fluidic_muscle_dmsp"   # relative to the study file
    file = "DMSP-20-300_MartensBoblan2017_A1.csv"
    rest_length = 0.300              # m, nominal muscle length L0
    inner_radius = 0.010             # m, needed by tondu_lopez
    description = "..."              # optional

    [pair]                           # optional: the muscle pair of the frequency response
    tau = 0.030                      # s, pressure time constant
    bias_pressure = 300e3            # Pa, co-contraction bias p0
    max_pressure = 600e3             # Pa, valve limit
    stroke = 0.025                   # m, half stroke of the suspension

The map file (layout of ``shared/data/fluidic_muscle_dmsp``): ``#`` comment lines, a
header ``pressure_Pa,F_N_at_L=<length>m,...``, then one row per gauge pressure (Pa)
with the force (N) at each muscle length (m). A force of 0 means that no force was
recorded there (the muscle was slack): such points are missing and are left out of
the fit and of every measure, not fitted as zeros.

The fit: the law's coefficients θ minimise ½ Σ (F(p_i, ε_i; θ) − F_i)² over the
measured points with Ipopt through CasADi (exact first and second derivatives,
coefficients scaled by their starting values, bounds from
:func:`workbench.actuators.muscle.law_parameters`). The starting point is a convex
least-squares fit with cvxpy of the coefficients in which the law is linear, the others
(``eps_e`` of the Tondu–Lopez law) fixed on a grid, keeping the best. Standard errors
come from the Gauss–Newton covariance σ² (JᵀJ)⁻¹, σ² = RSS/(N − n). The fit measure is
docs/science.md §5's NRMSE, ‖F_model − F_meas‖₂ / ‖F_meas − mean(F_meas)‖₂, applied to the
map's measured points (the model with its ``max(0, ·)``). A leave-one-length-out check
refits without each measured length and predicts it, to show how the law interpolates.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.actuators.muscle import (
    MODELS,
    MuscleForceLaw,
    MusclePair,
    law_parameters,
    muscle_force_expression,
)
from workbench.errors import InputError, SolverError
from workbench.outputs import install_text, write_csv, write_figure, write_text
from workbench.provenance import provenance
from workbench.tomlfile import read_toml

__all__ = [
    "ForceMap",
    "PairSettings",
    "ForceMapStudy",
    "ForceMapFit",
    "ForceMapResult",
    "load_force_map",
    "load_study",
    "fit_force_map",
    "run_study",
    "install_fit",
]

Progress = Callable[[str], None] | None

_TOP_KEYS = {
    "kind",
    "name",
    "model",
    "data_root",
    "file",
    "rest_length",
    "inner_radius",
    "description",
}
_PAIR_KEYS = {"tau", "bias_pressure", "max_pressure", "stroke"}
_HEADER_FORCE = re.compile(r"^F_N_at_L=([0-9.eE+-]+)m$")
#: Grid of the non-linear coefficients for the convex starting fit.
_GRID_POINTS = 25


# -- data -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ForceMap:
    """The measured points of a static force map (zeros removed).

    Attributes
    ----------
    file
        The map file.
    pressure
        Gauge pressure of each point (Pa).
    length
        Muscle length of each point (m).
    force
        Measured pulling force (N, > 0).
    pressures, lengths
        The grid of the file (Pa, m), including rows/columns without any force.
    """

    file: Path
    pressure: np.ndarray
    length: np.ndarray
    force: np.ndarray
    pressures: np.ndarray
    lengths: np.ndarray

    @property
    def n(self) -> int:
        """Number of measured points."""
        return int(self.force.size)


def load_force_map(path: str | Path) -> ForceMap:
    """Read a force-map CSV (layout in the module docstring); zeros are missing points.

    Parameters
    ----------
    path
        The CSV file.

    Raises
    ------
    InputError
        Missing file, wrong header or row layout, a value that is not a finite number,
        a negative pressure, length or force, or no measured (non-zero) point at all;
        the message names the file and the line.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("force-map file not found", str(path))
    with path.open(newline="") as fh:
        rows = [
            (i, row)
            for i, row in enumerate(csv.reader(fh), start=1)
            if row and not row[0].lstrip().startswith("#") and any(c.strip() for c in row)
        ]
    if not rows:
        raise InputError(
            "no header and no data (expected 'pressure_Pa,F_N_at_L=<L>m,...')", str(path)
        )
    line, header = rows[0]
    header = [h.strip() for h in header]
    if header[0] != "pressure_Pa" or len(header) < 2:
        raise InputError(
            f"line {line}: header must start with 'pressure_Pa' followed by 'F_N_at_L=<L>m' "
            f"columns, got {header[:3]}",
            str(path),
        )
    lengths = []
    for h in header[1:]:
        m = _HEADER_FORCE.match(h)
        if not m:
            raise InputError(
                f"line {line}: column {h!r} is not of the form 'F_N_at_L=<L>m'", str(path)
            )
        lengths.append(float(m.group(1)))
    lengths_arr = np.array(lengths)
    if not (np.all(np.isfinite(lengths_arr)) and np.all(lengths_arr > 0)):
        raise InputError(f"line {line}: muscle lengths must be positive, got {lengths}", str(path))
    pressures, P, L, F = [], [], [], []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(
                f"line {line}: {len(row)} values, expected {len(header)} (as the header)", str(path)
            )
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise InputError(f"line {line}: a value is not a number: {row}", str(path)) from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"line {line}: values must be finite: {row}", str(path))
        p, forces = values[0], values[1:]
        if p < 0 or any(f < 0 for f in forces):
            raise InputError(f"line {line}: negative pressure or force: {row}", str(path))
        pressures.append(p)
        for length, f in zip(lengths, forces, strict=True):
            if f > 0:  # 0 = no force recorded at that point: missing, not a zero force
                P.append(p)
                L.append(length)
                F.append(f)
    if not F:
        raise InputError(
            "no measured point (every force is 0 or there are no data rows)", str(path)
        )
    return ForceMap(
        file=path,
        pressure=np.array(P),
        length=np.array(L),
        force=np.array(F),
        pressures=np.array(pressures),
        lengths=lengths_arr,
    )


# -- study ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PairSettings:
    """The muscle pair whose frequency response the study reports.

    Attributes
    ----------
    tau
        Pressure time constant (s).
    bias_pressure
        Co-contraction bias p0 (Pa).
    max_pressure
        Valve limit p_max (Pa).
    stroke
        Half stroke of the suspension (m).
    """

    tau: float = 0.030
    bias_pressure: float = 300e3
    max_pressure: float = 600e3
    stroke: float = 0.025


@dataclass(frozen=True)
class ForceMapStudy:
    """A validated force-map study.

    Attributes
    ----------
    path
        The study file.
    name
        Study name (results folder, installed file name).
    model
        Force-law form.
    data_file
        The resolved map file.
    rest_length
        L0 (m).
    inner_radius
        r0 (m) or None.
    pair
        The pair of the frequency response.
    description
        Free text.
    """

    path: Path
    name: str
    model: str
    data_file: Path
    rest_length: float
    inner_radius: float | None
    pair: PairSettings = field(default_factory=PairSettings)
    description: str = ""


def _positive(spec: dict[str, Any], key: str, where: str, section: str = "") -> float:
    label = f"{section}.{key}" if section else key
    value = spec[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"key {label!r} = {value!r}: expected a number", where)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"key {label!r} = {value!r}: expected a positive finite number", where)
    return float(value)


def load_study(path: str | Path, data_root: str | Path | None = None) -> ForceMapStudy:
    """Read and validate a force-map study.

    Parameters
    ----------
    path
        The study TOML file.
    data_root
        Folder holding the map file; overrides the study's ``data_root`` (which is
        relative to the study file). If the file is not in it, its sub-folder named like
        the last part of the study's ``data_root`` is tried, so the shared data root
        itself may be given.

    Raises
    ------
    InputError
        Missing or unreadable study, unknown key, wrong ``kind``, unknown model, missing
        or bad value, missing map file; the message names the file and the key.
    """
    path = Path(path)
    where = str(path)
    spec = read_toml(path, "study")
    unknown = set(spec) - _TOP_KEYS - {"pair"}
    if unknown:
        raise InputError(
            f"unknown key(s) {sorted(unknown)}; expected some of {sorted(_TOP_KEYS | {'pair'})}",
            where,
        )
    if spec.get("kind") != "force_map":
        raise InputError(f"key 'kind' = {spec.get('kind')!r}: expected 'force_map'", where)
    for key in ("model", "file", "rest_length"):
        if key not in spec:
            raise InputError(f"missing key {key!r}", where)
    model = spec["model"]
    if model not in MODELS:
        raise InputError(f"key 'model' = {model!r}: expected one of {list(MODELS)}", where)
    rest_length = _positive(spec, "rest_length", where)
    inner_radius = None
    if "inner_radius" in spec:
        inner_radius = _positive(spec, "inner_radius", where)
    elif model == "tondu_lopez":
        raise InputError("missing key 'inner_radius' (m): model 'tondu_lopez' needs it", where)
    pair_spec = spec.get("pair", {})
    if not isinstance(pair_spec, dict):
        raise InputError("key 'pair' must be a table", where)
    unknown = set(pair_spec) - _PAIR_KEYS
    if unknown:
        expected = sorted(f"pair.{k}" for k in _PAIR_KEYS)
        raise InputError(
            f"unknown key(s) {sorted(f'pair.{k}' for k in unknown)}; expected some of {expected}",
            where,
        )
    pair = PairSettings(**{k: _positive(pair_spec, k, where, "pair") for k in pair_spec})
    if pair.bias_pressure > pair.max_pressure / 2:
        raise InputError(
            f"key 'pair.bias_pressure' = {pair.bias_pressure}: must not exceed "
            f"pair.max_pressure / 2 = {pair.max_pressure / 2} Pa",
            where,
        )
    name = spec.get("name", path.stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise InputError(f"key 'name' = {name!r}: expected letters, digits, '_', '-', '.'", where)
    file = spec["file"]
    if not isinstance(file, str) or not file:
        raise InputError(f"key 'file' = {file!r}: expected a file name", where)
    study_root = spec.get("data_root", ".")
    if not isinstance(study_root, str):
        raise InputError(f"key 'data_root' = {study_root!r}: expected a path", where)
    if data_root is not None:
        root = Path(data_root)
        candidates = [root / file, root / Path(study_root).name / file]
    else:
        root = (path.parent / study_root).resolve()
        candidates = [root / file]
    data_file = next((c for c in candidates if c.is_file()), None)
    if data_file is None:
        raise InputError(
            f"key 'file': map file {file!r} not found (looked in {[str(c) for c in candidates]})",
            where,
        )
    description = spec.get("description", "")
    return ForceMapStudy(
        path=path,
        name=name,
        model=model,
        data_file=data_file,
        rest_length=rest_length,
        inner_radius=inner_radius,
        pair=pair,
        description=str(description),
    )


# -- fitting ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ForceMapFit:
    """Ipopt's answer for one set of points.

    Attributes
    ----------
    theta
        Fitted coefficients (SI, order of :func:`law_parameters`).
    std_errors
        Gauss–Newton standard errors (same units); ``inf`` where undetermined.
    initial
        The starting coefficients (the convex cvxpy fit unless given).
    status, converged, iterations
        Ipopt's return status, whether it reports success, its iteration count.
    rss
        Residual sum of squares of the raw law (N²).
    """

    theta: np.ndarray
    std_errors: np.ndarray
    initial: np.ndarray
    status: str
    converged: bool
    iterations: int
    rss: float


def _residual_functions(
    model: str, inner_radius: float | None, n: int
) -> tuple[ca.Function, ca.Function]:
    """Mapped raw law F(p, ε; θ) over n points and its Jacobian in θ."""
    npar = len(law_parameters(model))
    p, e, th = ca.SX.sym("p"), ca.SX.sym("eps"), ca.SX.sym("theta", npar)
    raw = muscle_force_expression(model, p, e, th, inner_radius)
    one = ca.Function("law", [p, e, th], [raw, ca.gradient(raw, th)])
    P, E = ca.SX.sym("P", 1, n), ca.SX.sym("E", 1, n)
    F, J = one.map(n)(P, E, ca.repmat(th, 1, n))
    law = ca.Function("law_map", [P, E, th], [F.T])
    jac = ca.Function("law_jac", [P, E, th], [J.T])  # n × npar
    return law, jac


def _convex_start(
    model: str, inner_radius: float | None, pressure: np.ndarray, eps: np.ndarray, force: np.ndarray
) -> np.ndarray:
    """Convex least squares (cvxpy) in the linear coefficients, non-linear ones on a grid."""
    import cvxpy as cp

    params = law_parameters(model)
    npar = len(params)
    n = force.size
    law, jac = _residual_functions(model, inner_radius, n)
    # Which coefficients enter linearly: the Hessian of the law in them is zero.
    p, e, th = ca.SX.sym("p"), ca.SX.sym("eps"), ca.SX.sym("theta", npar)
    raw = muscle_force_expression(model, p, e, th, inner_radius)
    hess = ca.jacobian(ca.gradient(raw, th), th).sparsity()  # structural non-zeros
    nonlinear = [i for i in range(npar) if hess.has_nz(i, i)]
    linear = [i for i in range(npar) if i not in nonlinear]
    if len(nonlinear) > 1 or any(hess.has_nz(i, j) for i in linear for j in linear):
        # Not the case for the shipped laws: each is linear in all but at most one.
        raise InputError(f"model {model!r}: no convex starting fit (not linear in all but one)")
    grid: list[float | None] = [None]
    if nonlinear:
        q = params[nonlinear[0]]
        grid = list(np.geomspace(q.lower, q.upper, _GRID_POINTS))
    lo = np.array([params[i].lower for i in linear])
    hi = np.array([params[i].upper for i in linear])
    X = cp.Parameter((n, len(linear)))
    y = cp.Parameter(n)
    c = cp.Variable(len(linear))  # scaled coefficients c = θ_lin · column scale
    c_lo, c_hi = cp.Parameter(len(linear)), cp.Parameter(len(linear))
    problem = cp.Problem(cp.Minimize(cp.sum_squares(X @ c - y) / n), [c >= c_lo, c <= c_hi])
    fscale = float(np.std(force)) or 1.0
    best: tuple[float, np.ndarray] | None = None
    for g in grid:
        theta = np.array([q.nominal for q in params], dtype=float)
        if g is not None:
            theta[nonlinear[0]] = g
        theta[linear] = 0.0
        offset = np.array(law(pressure[None, :], eps[None, :], theta)).ravel()
        A = np.array(jac(pressure[None, :], eps[None, :], theta))[:, linear]
        scale = np.linalg.norm(A, axis=0) / math.sqrt(n)
        scale[scale == 0] = 1.0
        X.value = A / scale / fscale
        y.value = (force - offset) / fscale
        c_lo.value, c_hi.value = lo * scale, hi * scale
        problem.solve(solver="CLARABEL")
        if c.value is None or problem.status not in ("optimal", "optimal_inaccurate"):
            continue
        theta[linear] = c.value / scale
        rss = float(
            np.sum((np.array(law(pressure[None, :], eps[None, :], theta)).ravel() - force) ** 2)
        )
        if best is None or rss < best[0]:
            best = (rss, theta.copy())
    if best is None:
        raise SolverError(f"model {model!r}: the convex starting fit failed at every grid point")
    return best[1]


def fit_force_map(
    model: str,
    pressure: np.ndarray,
    contraction: np.ndarray,
    force: np.ndarray,
    inner_radius: float | None = None,
    start: np.ndarray | None = None,
    max_iter: int = 500,
) -> ForceMapFit:
    """Fit a muscle law to measured points with Ipopt (exact derivatives, bounds, scaling).

    Parameters
    ----------
    model
        ``"tondu_lopez"`` or ``"polynomial"``.
    pressure, contraction, force
        Measured points: gauge pressure (Pa), contraction ε (1), force (N).
    inner_radius
        r0 (m) for ``"tondu_lopez"``.
    start
        Starting coefficients (SI); default: the convex cvxpy fit.
    max_iter
        Ipopt iteration limit.

    Returns
    -------
    ForceMapFit
        Coefficients, Gauss–Newton standard errors, start, Ipopt status, iterations, RSS (N²).

    Raises
    ------
    InputError
        Fewer points than coefficients.
    """
    params = law_parameters(model)
    npar = len(params)
    n = force.size
    if n <= npar:
        raise InputError(f"{n} measured points cannot determine {npar} coefficients of {model!r}")
    theta0 = (
        _convex_start(model, inner_radius, pressure, contraction, force) if start is None else start
    )
    lo = np.array([q.lower for q in params])
    hi = np.array([q.upper for q in params])
    theta0 = np.clip(theta0, lo, hi)
    # Scale each coefficient by its start (or its nominal where the start is ~0).
    nominal = np.array([abs(q.nominal) for q in params])
    scale = np.where(np.abs(theta0) > 1e-9 * np.maximum(nominal, 1e-300), np.abs(theta0), nominal)
    law, jac = _residual_functions(model, inner_radius, n)
    z = ca.SX.sym("z", npar)
    fscale = float(np.std(force)) or 1.0
    r = (law(pressure[None, :], contraction[None, :], z * scale) - force) / fscale
    solver = ca.nlpsol(
        "force_map_fit",
        "ipopt",
        {"x": z, "f": 0.5 * ca.sumsqr(r) / n},
        {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": 1e-12,
            "ipopt.max_iter": max_iter,
        },
    )
    sol = solver(x0=theta0 / scale, lbx=lo / scale, ubx=hi / scale)
    stats = solver.stats()
    theta = np.array(sol["x"]).ravel() * scale
    res = np.array(law(pressure[None, :], contraction[None, :], theta)).ravel() - force
    rss = float(res @ res)
    J = np.array(jac(pressure[None, :], contraction[None, :], theta))
    sigma2 = rss / (n - npar)
    # Gauss–Newton covariance σ²(JᵀJ)⁻¹, computed in scaled coordinates for conditioning.
    # From the SVD J_s = U S Vᵀ: diag(V S⁻² Vᵀ) is never negative, and a direction the
    # data do not determine (S ≈ 0) shows as a huge or infinite error, not as noise.
    _, sv, vt = np.linalg.svd(J * scale, full_matrices=False)
    with np.errstate(divide="ignore"):
        inv_s2 = np.where(sv > 0, 1.0 / sv**2, np.inf)
    std = np.sqrt(sigma2 * (vt.T**2 @ inv_s2)) * scale
    return ForceMapFit(
        theta=theta,
        std_errors=std,
        initial=theta0,
        status=str(stats["return_status"]),
        converged=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        rss=rss,
    )


def _nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    """docs/science.md §5: ‖F_model − F_meas‖₂ / ‖F_meas − mean(F_meas)‖₂."""
    den = float(np.linalg.norm(measured - measured.mean()))
    return float(np.linalg.norm(model - measured)) / den if den > 0 else math.inf


# -- result -----------------------------------------------------------------------------------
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
    import cvxpy

    return {"casadi": ca.__version__, "cvxpy": cvxpy.__version__, "numpy": np.__version__}


# -- run --------------------------------------------------------------------------------------
def run_study(
    path: str | Path,
    data_root: str | Path | None = None,
    out: str | Path | None = None,
    progress: Progress = None,
) -> ForceMapResult:
    """Run a force-map study: load, fit, check, and (with ``out``) write the results.

    Parameters
    ----------
    path
        The study TOML file (layout in the module docstring).
    data_root
        Folder of the map file, overriding the study's ``data_root``.
    out
        If given, :meth:`ForceMapResult.write` writes the results there.
    progress
        Called with one-line progress messages (e.g. ``logging.info``).

    Returns
    -------
    ForceMapResult
        The fit. A fit that did not converge is returned with ``converged = False``
        (not raised), so that it can be inspected.
    """
    say = progress or (lambda _msg: None)
    study = load_study(path, data_root)
    data = load_force_map(study.data_file)
    eps = 1.0 - data.length / study.rest_length
    say(f"{study.name}: {data.n} measured points of {data.file.name}, model {study.model}")
    fit = fit_force_map(study.model, data.pressure, eps, data.force, study.inner_radius)
    say(f"{study.name}: Ipopt {fit.status} after {fit.iterations} iterations")
    params = law_parameters(study.model)
    law = MuscleForceLaw(
        model=study.model,
        values=dict(zip([q.name for q in params], fit.theta.tolist(), strict=True)),
        rest_length=study.rest_length,
        inner_radius=study.inner_radius,
        contraction_range=(float(eps.min()), float(eps.max())),
        source=f"{study.path.name} on {data.file.name}",
    )
    modelled = law.evaluate(data.pressure, eps)
    nrmse = _nrmse(modelled, data.force)
    law = replace(law, nrmse=nrmse)
    say(f"{study.name}: NRMSE {nrmse:.4f}")

    holdout = []
    for length in np.unique(data.length)[::-1]:
        keep = data.length != length
        if np.count_nonzero(keep) <= len(params):
            continue
        sub = fit_force_map(
            study.model,
            data.pressure[keep],
            eps[keep],
            data.force[keep],
            study.inner_radius,
            start=fit.theta,
        )
        sub_values = dict(zip(law.values, sub.theta.tolist(), strict=True))
        sub_law = MuscleForceLaw(study.model, sub_values, study.rest_length, study.inner_radius)
        pred = sub_law.evaluate(data.pressure[~keep], eps[~keep])
        meas = data.force[~keep]
        holdout.append(
            {
                "length": float(length),
                "contraction": float(1 - length / study.rest_length),
                "points": int(meas.size),
                "rmse": float(np.sqrt(np.mean((pred - meas) ** 2))),
                "nrmse": _nrmse(pred, meas) if meas.size > 1 else None,
                "converged": sub.converged,
            }
        )
    say(f"{study.name}: leave-one-length-out check over {len(holdout)} lengths")

    pair_cfg = study.pair
    try:
        pair = MusclePair(
            law,
            {"tau": pair_cfg.tau, "p0": pair_cfg.bias_pressure},
            max_pressure=pair_cfg.max_pressure,
            stroke=pair_cfg.stroke,
        )
    except InputError as err:
        raise InputError(f"table 'pair': {err}", str(study.path)) from None
    import control

    sys = pair.pressure_to_force(0.0)
    f_hz = np.geomspace(0.1, 100.0, 300)
    resp = control.frequency_response(sys, 2 * np.pi * f_hz)
    gain = np.abs(np.asarray(resp.magnitude).ravel())
    phase = np.degrees(np.asarray(resp.phase).ravel())
    # Half-power bandwidth (|H| = |H(0)|/√2): for a first-order lag exactly 1/(2π τ).
    bandwidth = float(control.bandwidth(sys, dbdrop=20 * math.log10(1 / math.sqrt(2))))
    bandwidth /= 2 * math.pi
    fmin, fmax = pair.force_range(0.0)
    pvec = pair.parameter_vector()
    pair_info = {
        "tau": pair_cfg.tau,
        "p0": pair_cfg.bias_pressure,
        "max_pressure": pair_cfg.max_pressure,
        "stroke": pair_cfg.stroke,
        "eps_mount": float(pvec[2]),
        "mount_length": pair.mount_length(),
        "dc_gain": float(np.asarray(control.dcgain(sys)).ravel()[0]),
        "bandwidth_hz": bandwidth,
        "force_min": fmin,
        "force_max": fmax,
    }
    points = pd.DataFrame(
        {
            "pressure_Pa": data.pressure,
            "length_m": data.length,
            "contraction": eps,
            "measured_N": data.force,
            "model_N": modelled,
            "residual_N": modelled - data.force,
        }
    )
    result = ForceMapResult(
        study=study.name,
        study_file=str(study.path),
        data_file=str(data.file),
        model=study.model,
        law=law,
        names=tuple(q.name for q in params),
        values=tuple(float(v) for v in fit.theta),
        std_errors=tuple(float(s) for s in fit.std_errors),
        units=tuple(q.unit for q in params),
        initial=tuple(float(v) for v in fit.initial),
        status=fit.status,
        converged=fit.converged,
        iterations=fit.iterations,
        nrmse=nrmse,
        rmse=float(np.sqrt(np.mean((modelled - data.force) ** 2))),
        max_error=float(np.max(np.abs(modelled - data.force))),
        points=points,
        holdout=tuple(holdout),
        pair=pair_info,
        frequency={"f_hz": f_hz, "gain": gain, "phase_deg": phase},
        versions=_versions(),
    )
    if out is not None:
        result.write(out)
        say(f"{study.name}: results written to {out}")
    return result


def install_fit(result: ForceMapResult, data_dir: str | Path, force: bool = False) -> Path:
    """Install a fitted law where designs read it: ``<data_dir>/<study>.json``.

    Parameters
    ----------
    result
        A converged force-map fit.
    data_dir
        The project's actuator data folder (``data/actuators``), created if needed.

    Returns
    -------
    Path
        The written file (model, coefficients SI, units, L0, r0, fitted contraction
        range, source study and data file, NRMSE, standard errors).
    """
    if not result.converged:
        raise SolverError(
            f"{result.study}: the fit did not converge ({result.status}); not installed"
        )
    target = Path(data_dir) / f"{result.study}.json"
    target.parent.mkdir(parents=True, exist_ok=True)
    law = {k: v for k, v in result.law.to_dict().items() if k != "source"}
    body = law | {
        "std_errors": dict(zip(result.names, map(_finite_or_none, result.std_errors), strict=True)),
        "provenance": provenance(
            Path(result.study_file).name,
            [Path(result.data_file).name],
            "workbench.identify.force_map",
            result.status,
            result.converged,
        ),
    }
    return install_text(target, json.dumps(body, indent=2, allow_nan=False) + "\n", force)
