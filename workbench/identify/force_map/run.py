"""Running a force-map study: load, fit, the leave-one-length-out check and the muscle
pair's frequency response (:func:`run_study`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.actuators.muscle import MuscleForceLaw, MusclePair, law_parameters
from workbench.errors import InputError
from workbench.identify.force_map.data import ForceMap, load_force_map
from workbench.identify.force_map.fit import ForceMapFit, _nrmse, fit_force_map
from workbench.identify.force_map.result import ForceMapResult, _versions
from workbench.identify.force_map.study import ForceMapStudy, load_study

__all__ = ["Progress", "run_study"]

Progress = Callable[[str], None] | None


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
        The study TOML file (layout in :mod:`workbench.identify.force_map`).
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
    holdout = _holdout(study, data, eps, fit, law)
    say(f"{study.name}: leave-one-length-out check over {len(holdout)} lengths")
    pair_info, frequency = _pair_response(study, law)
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
        points=_points(data, eps, modelled),
        holdout=tuple(holdout),
        pair=pair_info,
        frequency=frequency,
        versions=_versions(),
    )
    if out is not None:
        result.write(out)
        say(f"{study.name}: results written to {out}")
    return result


def _points(data: ForceMap, eps: np.ndarray, modelled: np.ndarray) -> pd.DataFrame:
    """Measured against modelled points: pressure Pa, length m, contraction, N."""
    return pd.DataFrame(
        {
            "pressure_Pa": data.pressure,
            "length_m": data.length,
            "contraction": eps,
            "measured_N": data.force,
            "model_N": modelled,
            "residual_N": modelled - data.force,
        }
    )


def _holdout(
    study: ForceMapStudy, data: ForceMap, eps: np.ndarray, fit: ForceMapFit, law: MuscleForceLaw
) -> list[dict[str, Any]]:
    """Leave one measured length out, refit from the full fit, predict that length."""
    params = law_parameters(study.model)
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
    return holdout


def _pair_response(
    study: ForceMapStudy, law: MuscleForceLaw
) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """The muscle pair of the study: its settings and measures, and its frequency
    response from the Δp command to the force at x = 0 (``f_hz``, ``gain`` N/Pa,
    ``phase_deg``)."""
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
    import control  # python-control is heavy: imported only for the pair's response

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
    return pair_info, {"f_hz": f_hz, "gain": gain, "phase_deg": phase}
