"""Installing a record fit where designs read it (``data/actuators/``), and loading it
back."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from workbench.actuators.base import ControlElement
from workbench.errors import InputError
from workbench.identify.records.result import (
    FLAG_RULES,
    IdentificationResult,
)
from workbench.identify.records.study import (
    make_element,
)
from workbench.jsonsafe import json_safe
from workbench.outputs import install_text
from workbench.provenance import file_of, provenance


# -- installing a fit for designs ---------------------------------------------------------------
def install_fit(
    result: IdentificationResult,
    data_dir: str | os.PathLike[str],
    extra: dict[str, Any] | None = None,
    force: bool = False,
) -> Path:
    """Write a fit where designs can use it without the measured data.

    Parameters
    ----------
    result
        An identification result.
    data_dir
        The project's ``data`` folder (the file goes to ``data_dir/actuators/``), or the
        ``actuators`` folder itself (a folder named ``actuators`` is used as is).
    extra
        Further entries of the file (e.g. a model choice's table), added as given.
    force
        Replace an installed fit of the same name that differs
        (:func:`workbench.outputs.install_text`: never through a symbolic link).

    Returns
    -------
    Path
        ``<actuators>/<study stem>.json`` with model, model options, parameters (SI),
        units, standard errors, the free parameters' bounds, the flags (``fit_status``,
        ``at_bound``, ``poorly_determined`` and their ``flag_rules``), provenance
        (:func:`workbench.provenance.provenance`: study, data files, date, Ipopt status)
        and mean NRMSE.
    """
    folder = Path(data_dir)
    if folder.name != "actuators":
        folder = folder / "actuators"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{result.study}.json"
    payload = {
        "model": result.model,
        "model_options": result.model_options,
        "parameters": result.parameters,
        "units": result.units,
        "standard_errors": result.standard_errors,
        "fixed": list(result.fixed),
        "bounds": result.bounds,
        "fit_status": result.fit_status,
        "at_bound": result.at_bound,
        "poorly_determined": result.poorly_determined,
        "flag_rules": FLAG_RULES,
        "provenance": provenance(
            Path(result.study_path).name,
            [file_of(r.file) for r in result.records],
            "workbench.identify.records",
            result.status,
            result.converged,
        ),
        "mean_nrmse": result.mean_nrmse(),
        "mean_nrmse_by_role": {r: result.mean_nrmse(r) for r in ("fit", "validate")},
        "reference_mean_nrmse": result.reference_mean_nrmse(),
        "records": [
            {"file": r.file, "role": r.role, "current": r.current, "nrmse": r.nrmse}
            for r in result.records
        ],
        "nrmse_definition": "||F_model - F_meas||_2 / ||F_meas - mean(F_meas)||_2 per record, "
        f"warm-up {result.warmup:g} s excluded (docs/science.md §5)",
        **(extra or {}),
    }
    return install_text(path, json.dumps(json_safe(payload), indent=2) + "\n", force)


def load_installed_fit(path: str | os.PathLike[str]) -> ControlElement:
    """The element of an installed fit (:func:`install_fit`), with its parameters.

    Parameters
    ----------
    path
        A ``data/actuators/<name>.json`` file.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read fitted actuator: {exc}", str(path)) from exc
    for key in ("model", "parameters"):
        if key not in data:
            raise InputError(f"missing key {key!r}", str(path))
    options = dict(data.get("model_options", {}))
    element = make_element(data["model"], options, str(path))
    element.values = {k: float(v) for k, v in data["parameters"].items()}
    element.parameter_vector(element.values)
    return element
