"""Identification of control elements from measured data (docs/science.md §5).

Two shapes of study: record-based (force records along a measured motion, fitted by
simulating the element over each whole record; :mod:`workbench.identify.records`) and
force maps (static force against input and stroke; :mod:`workbench.identify.force_map`).
A model-choice study (``models`` or ``[[candidates]]``) fits several candidate models to
the same records and tabulates NRMSE, parameter count, AIC and BIC
(:mod:`workbench.identify.model_choice`).
A third fits a body model, not a control element, to an apparent-mass or
transmissibility curve (:mod:`workbench.identify.apparent_mass`).
:func:`identify_study` reads a study file and dispatches on its shape: a study with
``[apparent_mass]`` is a body fit, one with ``[[records]]`` is record-based, any other
goes to the force-map fit.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from workbench.identify import apparent_mass, force_map, model_choice
from workbench.identify import records as _records
from workbench.identify.records import IdentificationResult, load_installed_fit
from workbench.identify.records.result import RESULT_FILES, set_aside_earlier_results
from workbench.outputs import write_text
from workbench.tomlfile import read_toml

__all__ = [
    "CHECKPOINT",
    "IdentificationResult",
    "identify_study",
    "install_fit",
    "load_installed_fit",
]

#: The file a record fit writes the moment Ipopt ends (its parameters, status and
#: objective), before the standard errors, figures and report: what a killed run keeps.
CHECKPOINT = "fitted_parameters.json"

log = logging.getLogger(__name__)


def identify_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> Any:
    """Run an identification study and write its results.

    Parameters
    ----------
    path
        The study file (TOML).
    data_root
        Folder of the measured data, overriding the study's ``data_root``.
    out
        Output folder; default ``results/<study stem>/`` under the current directory.
    progress
        Called with one-line progress messages (the CLI prints them on stderr);
        default: ``logging`` at INFO on the ``workbench.identify`` logger.

    Returns
    -------
    IdentificationResult, ApparentMassResult or the force-map fit's result
        Each carries ``status`` and ``converged``; a fit that did not converge is
        returned (and written), not raised. A record fit also writes
        :data:`CHECKPOINT` the moment Ipopt ends, before its other files.
    """
    path = Path(path)
    spec = read_toml(path, "study")
    out_dir = Path(out) if out is not None else Path.cwd() / "results" / path.stem
    say = progress or log.info
    if model_choice.is_model_choice(spec):  # several candidates on the same records
        choice = model_choice.run_choice_study(path, data_root=data_root, progress=say)
        choice.write(out_dir)
        say(f"results written to {out_dir}")
        return choice
    if "apparent_mass" in spec:  # a body model from a frequency-response curve
        body_fit = apparent_mass.run_study(path, data_root=data_root, progress=say)
        body_fit.write(out_dir)
        say(f"results written to {out_dir}")
        return body_fit
    if "records" in spec:
        kept = out_dir / CHECKPOINT

        def keep(fit: dict[str, Any]) -> None:  # the fit, the moment Ipopt ends
            out_dir.mkdir(parents=True, exist_ok=True)
            earlier = set_aside_earlier_results(out_dir, (*RESULT_FILES, CHECKPOINT))
            if earlier is not None:
                say(f"an earlier fit's results in {out_dir} moved to {earlier}")
            write_text(kept, json.dumps(fit, indent=2, allow_nan=True) + "\n")
            say(f"kept the fitted parameters in {kept} (standard errors, figures follow)")

        result = _records.run_study(path, data_root=data_root, progress=say, checkpoint=keep)
        result.write(out_dir)
        say(f"results written to {out_dir}")
        return result
    return force_map.run_study(path, data_root=data_root, out=out_dir, progress=say)


def install_fit(result: Any, data_dir: str | os.PathLike[str], force: bool = False) -> Path:
    """Install a fit where designs read it, for either study shape.

    Parameters
    ----------
    result
        A record-based :class:`IdentificationResult` (written by
        :func:`workbench.identify.records.install_fit`), a model-choice result (its
        chosen candidate, :func:`workbench.identify.model_choice.install_choice`) or a
        force-map result (written by ``workbench.identify.force_map.install_fit``).
    data_dir
        The ``data/actuators`` folder (for a record-based fit also the ``data`` folder,
        which gets ``actuators/`` appended).
    force
        Replace an installed fit of the same name that differs (never through a
        symbolic link: :func:`workbench.outputs.install_text`).

    Returns
    -------
    Path
        The file written, ``<data_dir>/<study stem>.json`` (a model choice: its
        ``install_as``).
    """
    if isinstance(result, model_choice.ModelChoiceResult):  # its chosen candidate
        return model_choice.install_choice(result, data_dir, force=force)
    if isinstance(result, IdentificationResult):
        return _records.install_fit(result, data_dir, force=force)
    return force_map.install_fit(result, data_dir, force=force)
