"""Provenance of a fitted actuator file: one set of keys for every writer.

A fitted actuator file (``data/actuators/<name>.json``) carries a top-level object

``"provenance": {"study": ..., "data_files": [...], "date": "YYYY-MM-DD",
"fitted_by": ..., "status": ..., "converged": ...}``

written by :func:`provenance` (from :func:`workbench.identify.records.install_fit` and
:func:`workbench.identify.force_map.install_fit`). :func:`read_provenance` returns that
object from a new file, and the same object from a file written before it with the old
keys (``source_study``, ``data_file``, ``fit_by``, ``date``, ``status``, ``converged``,
``records``), so old files still load.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import date
from typing import Any

__all__ = ["FITTED_BY", "PROVENANCE_KEYS", "file_of", "provenance", "read_provenance"]

#: The keys of the provenance object, in file order.
PROVENANCE_KEYS = ("study", "data_files", "date", "fitted_by", "status", "converged")

#: The writers of fitted actuator files.
FITTED_BY = ("workbench.identify.records", "workbench.identify.force_map")


def provenance(
    study: str,
    data_files: Sequence[str],
    fitted_by: str,
    status: str,
    converged: bool | None,
    day: date | None = None,
) -> dict[str, Any]:
    """The provenance object of a fitted actuator file.

    Parameters
    ----------
    study
        File name of the identification study (e.g. ``utfsm_mr_damper.toml``).
    data_files
        File names of the measured data the fit used, in study order (repeats dropped).
    fitted_by
        The writing module, one of :data:`FITTED_BY`.
    status
        Ipopt's return status of the fit.
    converged
        Whether the fit converged, or None when the writer does not say.
    day
        Date of the fit, default today.

    Returns
    -------
    dict
        ``{"study", "data_files", "date" (YYYY-MM-DD), "fitted_by", "status",
        "converged"}``.
    """
    if fitted_by not in FITTED_BY:
        raise ValueError(f"fitted_by {fitted_by!r}; expected one of {list(FITTED_BY)}")
    return {
        "study": study,
        "data_files": list(dict.fromkeys(data_files)),
        "date": (day or date.today()).isoformat(),
        "fitted_by": fitted_by,
        "status": status,
        "converged": converged,
    }


def read_provenance(document: dict[str, Any]) -> dict[str, Any]:
    """The provenance of a fitted actuator file, from the new or the old keys.

    Parameters
    ----------
    document
        The parsed JSON of the file.

    Returns
    -------
    dict
        The keys of :data:`PROVENANCE_KEYS`; what an old file does not record is None
        (``data_files``: an empty list). Old files: ``source_study`` → study,
        ``data_file`` or the files of ``records`` → data_files, ``fit_by`` → fitted_by
        (a file with ``source_study`` and no ``fit_by`` was written by
        ``workbench.identify.records``), ``date``, ``status``, ``converged`` (True for
        a force-map file, which is installed only when converged).
    """
    new = document.get("provenance")
    if isinstance(new, dict):
        out = {key: new.get(key) for key in PROVENANCE_KEYS}
        out["data_files"] = list(out["data_files"] or [])
        return out
    if "data_file" in document:
        files = [document["data_file"]]
    else:
        records = document.get("records") or []
        files = [file_of(r["file"]) for r in records if isinstance(r, dict) and "file" in r]
    fitted_by = document.get("fit_by")
    if fitted_by is None and "source_study" in document:
        fitted_by = FITTED_BY[0]
    converged = document.get("converged")
    if converged is None and fitted_by == FITTED_BY[1] and "status" in document:
        converged = True  # force_map installs converged fits only
    return {
        "study": document.get("source_study"),
        "data_files": list(dict.fromkeys(files)),
        "date": document.get("date"),
        "fitted_by": fitted_by,
        "status": document.get("status"),
        "converged": converged,
    }


def file_of(label: str) -> str:
    """The data file of a record label (a split record is ``<file>:fit`` or
    ``<file>:validate``).

    Parameters
    ----------
    label
        A record's name in results.
    """
    for part in (":fit", ":validate"):
        if label.endswith(part):
            return label[: -len(part)]
    return label
