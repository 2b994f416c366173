"""Installing a fitted force law where designs read it (``data/actuators/<study>.json``)."""

from __future__ import annotations

import json
from pathlib import Path

from workbench.errors import SolverError
from workbench.identify.force_map.result import ForceMapResult, _finite_or_none
from workbench.outputs import install_text
from workbench.provenance import provenance

__all__ = ["install_fit"]


def install_fit(result: ForceMapResult, data_dir: str | Path, force: bool = False) -> Path:
    """Install a fitted law where designs read it: ``<data_dir>/<study>.json``.

    Parameters
    ----------
    result
        A converged force-map fit.
    data_dir
        The project's actuator data folder (``data/actuators``), created if needed.
    force
        Replace an installed fit of the same name that differs (never through a
        symbolic link: :func:`workbench.outputs.install_text`).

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
