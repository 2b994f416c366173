"""The whole chain for a design: ``workbench run`` (DESIGN.md, "What a user does").

1. the passive seat on the design's record;
2. the Pareto front of each controlled system the design has (semi-active, active,
   ideal), traced in parallel worker processes (one per core, at most two here) —
   each worker rebuilds the design from its file, since CasADi objects do not cross
   processes;
3. the comparison of the systems (table, fronts, transmissibility, step response) with
   the LQ baseline, and the report.

Every result is written to the output folder as soon as it exists.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from workbench.compare import write_run_report
from workbench.errors import InputError, SolverError
from workbench.identify import identify_study, install_fit
from workbench.limit_comparison import LimitSettings
from workbench.outputs import versions, write_json
from workbench.pareto.points_log import PointsLog, points_path
from workbench.provenance import read_provenance
from workbench.report import write_evaluation, write_front
from workbench.studies import Design, load_design

__all__ = ["refit_elements", "run_design", "trace_fronts", "stored_or_traced_fronts"]

log = logging.getLogger("workbench")

REPO = Path(__file__).resolve().parents[1]


def _worker_logging(prefix: str) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"workbench{prefix}: %(message)s"))
    root = logging.getLogger("workbench")
    root.handlers[:] = [handler]
    root.setLevel(logging.INFO)
    root.propagate = False


def _trace_one(
    design_path: str,
    system: str,
    out: str,
    quiet: bool,
    worker: bool = True,
    element_dir: str | None = None,
    resume: bool = False,
) -> dict[str, Any]:
    """Trace one front from the design file and write it; return its JSON.

    In a worker process (``worker``) the workbench logger is set up there first. Each
    finished point goes to ``out/points_<system>.jsonl``; with ``resume`` the front goes
    on after the points there (:func:`_points_log`).
    """
    if worker and not quiet:
        _worker_logging(f" [{system}]")
    elif worker:
        logging.getLogger("workbench").setLevel(logging.WARNING)
    design = load_design(design_path, element_dir)
    problem = design.pareto_problem(system, progress=logging.getLogger("workbench").info)
    passive = design.simulate("passive").summary(design.suspension.travel_kind)
    front = problem.trace(
        system,
        passive={k: passive[k] for k in ("tfe", "travel", "travel_rms")},
        points_log=_points_log(design, system, problem, Path(out), resume),
    )
    write_front(design, front, Path(out))
    return front.to_json()


def _points_log(design: Design, system: str, problem: Any, out: Path, resume: bool) -> PointsLog:
    """The front's points file: read back with ``resume`` where it is this trace's, else
    begun afresh (a missing file, or one of another design or settings, with a warning:
    a run resumed goes on with what it can)."""
    header = PointsLog.make_header(
        design.name, system, Path(design.path).read_bytes(), problem.settings
    )
    path = points_path(out, system)
    if resume and path.is_file():
        try:
            return PointsLog.resume(path, header)
        except InputError as err:
            log.warning("%s: %s; tracing the %s front afresh", path, err, system)
    return PointsLog.begin(path, header)


def trace_fronts(
    design: Design,
    systems: list[str],
    out: Path,
    workers: int | None = None,
    resume: bool = False,
) -> dict[str, dict[str, Any]]:
    """Trace the fronts of ``systems`` in parallel processes; returns their JSON by system.

    Parameters
    ----------
    design : Design
        The study (its file is what the workers load).
    systems : list of str
        Controlled systems to trace.
    out : Path
        Output folder: each front lands there as ``pareto_<system>.json`` when it is done,
        each finished point in ``points_<system>.jsonl`` as it finishes.
    workers : int or None
        Worker processes (default: ``WORKBENCH_WORKERS`` if set, else the number of
        cores, at most the number of systems).
    resume : bool
        Continue each front from the points in ``points_<system>.jsonl`` (``run
        --resume``; a front without a points file of this trace is traced afresh).
    """
    if not systems:
        return {}
    env = os.environ.get("WORKBENCH_WORKERS")
    workers = workers or (int(env) if env and env.isdigit() and int(env) > 0 else None)
    workers = workers or min(len(systems), os.cpu_count() or 1)
    quiet = log.getEffectiveLevel() > logging.INFO
    results: dict[str, dict[str, Any]] = {}
    edir = str(design.element_dir) if design.element_dir is not None else None
    if workers == 1:
        for system in systems:
            results[system] = _trace_one(
                str(design.path), system, str(out), quiet, False, edir, resume
            )
        return results
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = {
            pool.submit(_trace_one, str(design.path), s, str(out), quiet, True, edir, resume): s
            for s in systems
        }
        for fut in as_completed(futures):
            system = futures[fut]
            try:
                results[system] = fut.result()
            except BrokenProcessPool as err:  # a worker died (killed, crashed in C++)
                done = [f"pareto_{s}.json" for s in results] or ["none"]
                raise SolverError(
                    f"the worker tracing the {system} front died ({err}); fronts already "
                    f"written to {out}: {', '.join(done)}"
                ) from None
            log.info("%s front done", system)
    return results


def stored_or_traced_fronts(
    design: Design, out: Path, refresh: bool = False
) -> dict[str, dict[str, Any]]:
    """Fronts of the design's semi-active and active systems, and of its passive seat where
    it has ``[passive] design_bounds``: stored or freshly traced.

    A front stored in ``out/pareto_<system>.json`` is used when it was traced from the
    same resolved study (same digest); otherwise (or with ``refresh``, or when the file
    is not a readable front) it is traced, and the file written anew.

    Parameters
    ----------
    design : Design
        The study.
    out : Path
        Output folder: where the stored fronts are, and the traced ones are written.
    refresh : bool
        Trace every front anew, stored or not.

    Returns
    -------
    dict of str to dict
        Front JSON by system.
    """
    systems = [s for s in ("semi-active", "active") if s in design.systems]
    if design.passive_settings is not None:
        systems.append("passive")
    fronts: dict[str, dict[str, Any]] = {}
    missing = []
    for system in systems:
        path = out / f"pareto_{system}.json"
        if path.is_file() and not refresh:
            try:
                data = json.loads(path.read_text())
            except ValueError as err:  # also a file that is not UTF-8
                log.warning(
                    "the stored %s front %s is not JSON (%s): tracing it", system, path, err
                )
                data = None
            study = data.get("study") if isinstance(data, dict) else None
            if isinstance(study, dict) and study.get("digest") == design.digest():
                log.info("using the stored %s front %s", system, path)
                fronts[system] = data
                continue
        missing.append(system)
    if missing:
        log.info("tracing the %s front(s)", ", ".join(missing))
        fronts |= trace_fronts(design, missing, out)
    return {s: fronts[s] for s in systems}


def _element_files(design: Design) -> list[Path]:
    """The fitted-element files the design's systems read (``element``, ``nlp_element``)."""
    files: list[Path] = []
    for name in design.systems:
        section = design.raw.get(name, {})
        for key in ("element", "nlp_element"):
            if isinstance(section.get(key), str):
                path = (design.path.parent / section[key]).resolve()
                if path not in files:
                    files.append(path)
    return files


def refit_elements(
    design: Design,
    out: Path,
    studies_dir: Path = REPO / "identification",
    data_root: Path | None = None,
) -> Path:
    """Identify the design's fitted elements afresh from the measured data.

    Each fitted-element file the design reads names the identification study it came
    from (``source_study``); that study is run again (on the measured records or force
    map it names), its results are written to ``out/refit/<study>/`` and its fit to
    ``out/refit/actuators/<study>.json``, the folder :func:`load_design` then reads
    instead of ``data/actuators/``. Nothing tracked is changed.

    Parameters
    ----------
    design : Design
        The study.
    out : Path
        The run's output folder.
    studies_dir : Path
        Where the identification studies are (default: the project's ``identification/``).
    data_root : Path or None
        Folder of the measured data, overriding each study's ``data_root``.

    Returns
    -------
    Path
        The folder of the refitted element files.

    Raises
    ------
    InputError
        When an element file names no study, the study is missing, or its measured data
        are not there (the message says so).
    SolverError
        When a fit does not converge (its partial results are written first).
    """
    folder = out / "refit" / "actuators"
    folder.mkdir(parents=True, exist_ok=True)
    files = _element_files(design)
    if not files:
        raise InputError("--refit: the design has no fitted element to refit", str(design.path))
    for k, path in enumerate(files, start=1):
        try:
            study_name = read_provenance(json.loads(path.read_text()))["study"]
        except (OSError, ValueError) as err:
            raise InputError(f"--refit: cannot read the element file: {err}", str(path)) from None
        if not study_name:
            raise InputError("--refit: the element file names no source_study", str(path))
        study = studies_dir / study_name
        if not study.is_file():
            raise InputError(
                f"--refit: the identification study {study_name!r} of {path.name} is not in "
                f"{studies_dir}",
                str(design.path),
            )
        log.info("      refit %d/%d: %s (study %s)", k, len(files), path.name, study)
        try:
            result = identify_study(
                study, data_root=data_root, out=out / "refit" / study.stem, progress=log.info
            )
        except InputError as err:  # the message names the study file already
            missing = "not found" in str(err) or "does not exist" in str(err)
            lead = f"--refit needs the measured data of {study.name}" if missing else "--refit"
            raise InputError(f"{lead}: {err}") from None
        if not getattr(result, "converged", True):
            raise SolverError(
                f"--refit: the fit of {study.name} did not converge (status "
                f"{getattr(result, 'status', '?')}); its results are in {out / 'refit'}"
            )
        target = install_fit(result, folder)
        if target.name != path.name:  # the design reads the file by its own name
            target.replace(folder / path.name)
    return folder


def run_design(
    design: Design,
    out: Path,
    refit: bool = False,
    data_root: Path | None = None,
    limit: LimitSettings | None = None,
    resume: bool = False,
) -> dict[str, Any]:
    """The whole chain the workbench does for a design, with a report.

    Parameters
    ----------
    design : Design
        The study.
    out : Path
        Output folder.
    refit : bool
        Identify the fitted elements afresh from the measured data first
        (:func:`refit_elements`) and use those fits for this run only.
    data_root : Path or None
        With ``refit``: folder of the measured data, overriding the studies' own.
    limit : LimitSettings or None
        Also each system's limit of performance beside its front (``run --limit``);
        ``None``: not traced.
    resume : bool
        Continue each front from its points file in ``out`` (``run --resume``).

    Returns
    -------
    dict
        The run's summary (also written as ``run.json``).
    """
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    controlled = [s for s in ("semi-active", "active") if s in design.systems]
    if design.passive_settings is not None:  # the passive seat's own front, the baseline
        controlled.append("passive")
    steps = 2 + bool(controlled) + bool(refit)
    if refit:
        log.info("[1/%d] %s: fresh identification of the fitted elements", steps, design.name)
        design = load_design(design.path, refit_elements(design, out, data_root=data_root))
        steps_done = 1
    else:
        steps_done = 0
    log.info(
        "[%d/%d] %s: passive seat, %.0f s at %.0f Hz",
        steps_done + 1,
        steps,
        design.name,
        design.excitation.duration or design.base_motion().t[-1],
        design.excitation.fs,
    )
    sim = design.simulate("passive")
    write_evaluation(design, sim, out)
    passive = sim.summary(design.suspension.travel_kind)
    log.info("      TFE %.3f, travel %.2f mm", passive["tfe"], passive["travel"] * 1e3)
    warning = design.travel_warning(passive)
    if warning:
        log.warning("      warning: %s", warning)
    fronts: dict[str, dict[str, Any]] = {}
    if controlled:
        log.info(
            "[%d/%d] Pareto fronts of %s (in parallel)",
            steps_done + 2,
            steps,
            ", ".join(controlled),
        )
        fronts = trace_fronts(design, controlled, out, resume=resume)
    log.info("[%d/%d] comparison and report", steps, steps)
    result = write_run_report(design, passive, fronts, out, limit=limit)
    result["seconds"] = time.perf_counter() - t0
    if design.element_dir is not None:
        result["refit"] = str(design.element_dir)
    write_json(out / "run.json", result | {"study": design.describe(), "versions": versions()})
    return result
