"""Installing a fitted body as a body file (``data/bodies/<study>.json``) that a design
names with ``[body] preset_file``."""

from __future__ import annotations

import json
import os
from datetime import date
from pathlib import Path

from workbench.errors import InputError
from workbench.identify.apparent_mass.result import ApparentMassResult, _body_payload
from workbench.jsonsafe import json_safe
from workbench.outputs import install_text

__all__ = ["install_body"]

#: The module named in a body file's ``provenance.fitted_by``.
FITTED_BY = "workbench.identify.apparent_mass"


def install_body(
    result: ApparentMassResult, folder: str | os.PathLike[str], force: bool = False
) -> Path:
    """Write a fitted body as a body file that a design names with ``preset_file``.

    Parameters
    ----------
    result
        A converged fit.
    folder
        The ``data/bodies`` folder (created if missing).
    force
        Replace an installed body file of the same name that differs (never through a
        symbolic link: :func:`workbench.outputs.install_text`).

    Returns
    -------
    Path
        ``<folder>/<study>.json`` in the format read by
        :func:`workbench.body.load_body_file`: axis, masses (kg), links (a, b, c in N/m,
        d in N s/m; no b for a link to an immovable part), the anchors the fit assumed,
        occupant mass (kg), standard errors, and ``provenance``: the keys every fitted
        file carries (``study``, ``data_files``, ``date``, ``fitted_by``, ``status``,
        ``converged``) and the body fit's own (curve, mass, body, anchors, interface,
        total mass, NRMSE, points).

    Raises
    ------
    InputError
        Naming the study, for a fit that did not converge or that does not determine
        every free parameter (nothing is written).
    """
    src = str(result.study.path)
    if not result.converged:
        raise InputError(f"body not installed: the fit did not converge ({result.status})", src)
    if not result.identifiable:
        raise InputError(
            "body not installed: the curve does not determine every free parameter "
            f"(undetermined: {result.null_direction}); fix the total mass (static_mass, "
            "fix_total_mass) or free fewer parameters",
            src,
        )
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{result.study.name}.json"
    st = result.study
    payload = {
        "format": "workbench body 1",
        **_body_payload(result.body),
        "anchors": st.anchors,
        "units": {"masses": "kg", "c": "N/m", "d": "N s/m", "occupant_mass": "kg"},
        "standard_errors": {p.name: p.standard_error for p in result.parameters if p.free},
        "note": result.body.note,
        "provenance": {
            "study": Path(st.path).name,
            "data_files": [Path(result.curve.file).name],
            "date": date.today().isoformat(),
            "fitted_by": FITTED_BY,
            "status": result.status,
            "converged": result.converged,
            "curve": st.curve,
            "mass": st.mass,
            "body": st.body_source,
            "anchors": st.anchors,
            "interface": st.interface,
            "fix_total_mass": st.fix_total_mass,
            "static_mass": st.static_mass,
            "nrmse_magnitude": result.nrmse_magnitude,
            "nrmse_phase": result.nrmse_phase,
            "points": int(result.curve.frequency_hz.size),
        },
    }
    return install_text(path, json.dumps(json_safe(payload), indent=2) + "\n", force)
