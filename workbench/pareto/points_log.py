"""Each finished point of a trace written as it finishes, and a trace resumed from them.

``workbench pareto DESIGN --system S --out DIR`` appends every point of the front to
``DIR/points_<system>.jsonl`` the moment it is finished (:class:`PointsLog`), and
``pareto --resume`` continues the front from the points already there
(:func:`trace_front`). The file is JSON lines, rewritten whole at every point
(:func:`workbench.outputs.write_text`: a temporary file, then a rename), so a killed run
leaves the points it finished and never half a line. Its first line is the header:

- ``kind`` (``"workbench pareto points"``), ``version``, ``design``, ``system``;
- ``fingerprint``: SHA-256 of the design file's bytes and of the trace's settings (the
  :class:`workbench.pareto.ParetoSettings` with every override, e.g. ``--points``);
- ``settings``: those settings, to name what differs when a resume is refused.

Each further line is one finished point, in the order the tracer finishes them
(No. 1, No. N, then No. 2 … N − 1):

- ``point``: the :class:`workbench.pareto.FrontPoint` as the front file stores it (ε,
  parameters, the exact model's TFE and travel, status, margins, iterations, seconds);
- ``theta``: the decision vector of the exact answer (``null`` without one), re-evaluated
  on the exact model to warm-start the points after it;
- ``gap``: the KS gap (m) the tracer carries with the point; ``state``: the problem's own
  (its last KS gap ``ks_gap``, m; ``duals``, the multipliers kept for warm starts,
  :mod:`workbench.pareto.continuation`); ``rng``: the random generator's state after the point
  (of the seeded starts, ``seed`` in the header's settings);
- ``evaluations``, ``seconds``: the front's model evaluations and wall time so far.

A resumed trace restores all of that and walks on exactly as the uninterrupted one
(the same ε, warm starts, KS gaps and random starts), so its front is the same.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import InputError
from workbench.jsonsafe import json_safe
from workbench.outputs import safe_stem, write_text
from workbench.pareto.finish import finish_front, front_point, report_point
from workbench.pareto.results import Front, FrontPoint
from workbench.pareto.settings import ParetoSettings
from workbench.pareto.tracer import EpsilonTracer, Finished

__all__ = ["POINTS_KIND", "PointsLog", "points_path", "trace_fingerprint", "trace_front"]

#: The header's ``kind``.
POINTS_KIND = "workbench pareto points"
_VERSION = 1
_KEYS = ("point", "theta", "gap", "state", "rng", "evaluations", "seconds")


def points_path(out: Path, system: str) -> Path:
    """Where a front's points go: ``<out>/points_<system>.jsonl``.

    Parameters
    ----------
    out : Path
        The output folder.
    system : str
        The system's label.

    Returns
    -------
    Path
        The points file.
    """
    return Path(out) / f"points_{safe_stem(system)}.jsonl"


def trace_fingerprint(design_text: bytes, system: str, settings: ParetoSettings) -> str:
    """SHA-256 (hex) of the design file's content, the system and the trace's settings.

    Parameters
    ----------
    design_text : bytes
        The design file's content.
    system : str
        The system traced.
    settings : ParetoSettings
        The trace's settings (with every override).

    Returns
    -------
    str
        The fingerprint.
    """
    h = hashlib.sha256(design_text)
    h.update(b"\0" + system.encode("utf-8") + b"\0")
    h.update(_line(asdict(settings)).encode("utf-8"))
    return h.hexdigest()


def _line(obj: Any) -> str:
    """One line of JSON (NaN as null; floats written to round-trip exactly)."""
    return json.dumps(json_safe(obj), allow_nan=False, ensure_ascii=False)


@dataclass
class PointsLog:
    """The points file of one trace: its header and the points finished so far.

    Attributes
    ----------
    path
        The file (``points_<system>.jsonl``).
    header
        The first line: ``kind``, ``version``, ``design``, ``system``, ``fingerprint``,
        ``settings``.
    entries
        The finished points read back (``resume``) or written so far, each a dict with
        the keys of the module's docstring.
    """

    path: Path
    header: dict[str, Any]
    entries: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def make_header(
        cls,
        design: str,
        system: str,
        design_text: bytes,
        settings: ParetoSettings,
        epsilons: list[float] | None = None,
    ) -> dict[str, Any]:
        """The header of a trace's points file.

        Parameters
        ----------
        design : str
            The design's name.
        system : str
            The system traced.
        design_text : bytes
            The design file's content (fingerprinted).
        settings : ParetoSettings
            The trace's settings.
        epsilons : list of float, optional
            The travel limits ε (m) of a ``pareto --epsilon`` run (fingerprinted; the
            header's ``epsilons``), solved in their order.

        Returns
        -------
        dict
            The header.
        """
        header = {
            "kind": POINTS_KIND,
            "version": _VERSION,
            "design": design,
            "system": system,
            "fingerprint": trace_fingerprint(design_text, system, settings),
            "settings": json_safe(asdict(settings)),
        }
        if epsilons is not None:
            header["epsilons"] = [float(e) for e in epsilons]
            text = design_text + b"\0epsilons " + _line(header["epsilons"]).encode("utf-8")
            header["fingerprint"] = trace_fingerprint(text, system, settings)
        return header

    @classmethod
    def begin(cls, path: Path, header: dict[str, Any]) -> PointsLog:
        """A fresh points file holding only the header (an older one is replaced).

        Parameters
        ----------
        path : Path
            The file.
        header : dict
            Its first line (:meth:`make_header`).

        Returns
        -------
        PointsLog
            The log, with no entries.
        """
        log = cls(Path(path), header)
        log._write()
        return log

    @classmethod
    def resume(cls, path: Path, header: dict[str, Any]) -> PointsLog:
        """The points already finished, read back; refused when they are of another trace.

        Parameters
        ----------
        path : Path
            The points file.
        header : dict
            The header this run would write (:meth:`make_header`).

        Returns
        -------
        PointsLog
            The log with the entries read.

        Raises
        ------
        InputError
            No file; a line that is not whole JSON; a header of another design, system or
            settings; a point missing a key or out of the trace's order.
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(
                f"--resume: no points file {path.name} in {path.parent}; trace without "
                "--resume first (every finished point is written there)",
                str(path),
            )
        rows = []
        for no, text in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if not text.strip():
                continue
            try:
                rows.append(json.loads(text))
            except json.JSONDecodeError as err:
                raise InputError(
                    f"points file line {no} is not a whole JSON line ({err.msg}): truncated "
                    "or edited; delete it to resume from the points before it",
                    str(path),
                ) from None
        if not rows or not isinstance(rows[0], dict) or rows[0].get("kind") != POINTS_KIND:
            raise InputError(f"not a points file: its first line is no {POINTS_KIND!r}", str(path))
        _same_trace(rows[0], header, path)
        log = cls(path, header, rows[1:])
        log._check_order()
        return log

    def _check_order(self) -> None:
        """Every entry has its keys, in the order the tracer finishes points."""
        eps = self.header.get("epsilons")
        n = int(self.header["settings"]["points"]) if eps is None else len(eps)
        order = [1, n, *range(2, n)] if eps is None else list(range(1, n + 1))
        if len(self.entries) > n:
            raise InputError(
                f"points file: {len(self.entries)} points for a front of {n}", str(self.path)
            )
        for k, e in enumerate(self.entries):
            missing = [key for key in _KEYS if not isinstance(e, dict) or key not in e]
            if missing:
                raise InputError(f"points file line {k + 2}: no key {missing}", str(self.path))
            got = e["point"].get("point") if isinstance(e["point"], dict) else None
            if got != order[k]:
                raise InputError(
                    f"points file line {k + 2}: point No. {got}, expected No. {order[k]} "
                    "(the trace finishes No. 1, No. N, then No. 2 … N − 1)",
                    str(self.path),
                )

    def append(self, entry: dict[str, Any]) -> None:
        """Add a finished point and rewrite the file whole.

        Parameters
        ----------
        entry : dict
            The point's line (keys of the module's docstring).
        """
        self.entries.append(json.loads(_line(entry)))
        self._write()

    def _write(self) -> None:
        lines = [_line(self.header), *(_line(e) for e in self.entries)]
        write_text(self.path, "\n".join(lines) + "\n")


def _same_trace(found: dict[str, Any], header: dict[str, Any], path: Path) -> None:
    """Refuse a points file whose header is not this trace's, naming what differs."""
    if found.get("fingerprint") == header["fingerprint"]:
        return
    what = []
    for key in ("design", "system", "epsilons"):
        if found.get(key) != header.get(key):
            what.append(f"{key} {found.get(key)!r} (this run: {header.get(key)!r})")
    old, new = found.get("settings") or {}, header["settings"]
    what += [
        f"{k} {old.get(k)!r} (this run: {new.get(k)!r})"
        for k in sorted(set(old) | set(new))
        if old.get(k) != new.get(k)
    ]
    raise InputError(
        "--resume: the points file is of another trace: "
        + ("; ".join(what) if what else "the design file's content changed")
        + "; trace without --resume to start afresh",
        str(path),
    )


def _point_of(row: dict[str, Any]) -> FrontPoint:
    """A :class:`FrontPoint` back from its JSON (``null`` -> NaN for the float fields)."""
    kw: dict[str, Any] = {}
    for f in FrontPoint.__dataclass_fields__.values():
        if f.name not in row:
            continue
        v = row[f.name]
        if v is None and f.type == "float":
            v = math.nan
        elif isinstance(v, list):
            v = tuple(v)
        kw[f.name] = v
    return FrontPoint(**kw)


def _restored(problem: Any, log: PointsLog) -> list[Finished]:
    """The finished points of ``log`` for the tracer; the answers it needs re-evaluated.

    The tracer warm-starts from No. 1, No. N and the last point finished (an
    ``--epsilon`` run: the last point with an answer): those answers are re-evaluated
    on the exact model from their decision vectors (deterministic, so the same
    evaluations; checked against the stored TFE).
    """
    out = []
    need = {0, 1, len(log.entries) - 1}
    if "epsilons" in log.header:
        with_answer = [k for k, e in enumerate(log.entries) if e["theta"] is not None]
        need = set(with_answer[-1:])
    for k, e in enumerate(log.entries):
        answer = None
        fp = _point_of(e["point"])
        if k in need and e["theta"] is not None:
            answer = problem.evaluate_theta(np.asarray(e["theta"], dtype=float))
            if not math.isclose(answer.tfe, fp.tfe, rel_tol=1e-9, abs_tol=1e-12):
                raise InputError(
                    f"--resume: point No. {fp.point} re-evaluates to TFE {answer.tfe:.9g}, "
                    f"stored {fp.tfe:.9g}: the model or its data changed since it was written",
                    str(log.path),
                )
        out.append(Finished(fp, answer, e["gap"], e["rng"], e["state"]))
    return out


def trace_front(
    problem: Any,
    system: str,
    passive: dict[str, float] | None = None,
    epsilons: list[float] | None = None,
    points_log: PointsLog | None = None,
) -> Front:
    """Trace a :class:`workbench.pareto.ParetoProblem`'s front (``ParetoProblem.trace``).

    Parameters
    ----------
    problem : ParetoProblem
        The problem.
    system : str
        The system's label.
    passive : dict, optional
        The passive seat's summary, stored with the front.
    epsilons : list of float, optional
        Travel limits ε (m) to solve at instead of the trace (its points file is
        ``points_<system>_epsilon.jsonl``, whose header holds them).
    points_log : PointsLog, optional
        Where each finished point is written; with entries, the trace resumes after them.

    Returns
    -------
    Front
        The front, its points flagged, spread over fresh records, delay-checked.
    """
    problem.reset()
    e0 = problem.evaluations  # the front counts its own evaluations only
    s = problem.settings
    n = len(epsilons) if epsilons else s.points
    t_start = time.perf_counter()
    resumed: list[Finished] = []
    if points_log is not None and points_log.entries:
        resumed = _restored(problem, points_log)
        last = points_log.entries[-1]
        e0 = problem.evaluations - int(last["evaluations"])
        t_start -= float(last["seconds"])
        problem.progress(
            f"  {system}: resumed after {len(resumed)} of {n} points from {points_log.path}"
        )
    problem.inside.label, problem.inside.of = system, n

    def record(no: int, eps: float, answer: Any, iters: int, t0: float) -> FrontPoint:
        fp = front_point(problem, no, eps, answer, iters, t0)
        report_point(problem, system, n, fp)
        return fp

    def failed(no: int) -> FrontPoint:
        nan = math.nan
        return FrontPoint(no, nan, nan, nan, nan, nan, "failed", nan)

    def finished(done: Finished) -> None:
        theta = None if done.answer is None else problem.theta_of(done.answer).tolist()
        entry = {"point": done.point.to_json(), "theta": theta, "gap": done.gap}
        entry |= {"state": done.state, "rng": done.rng}
        entry |= {"evaluations": problem.evaluations - e0}
        points_log.append(entry | {"seconds": time.perf_counter() - t_start})

    tracer = EpsilonTracer(
        problem, problem.travel_limit, n, s.starts, s.seed, record, failed, resumed=resumed
    )
    if points_log is not None:
        tracer.finished = finished
    points = tracer.trace() if epsilons is None else tracer.at_epsilons(epsilons)
    problem.inside.label = ""
    return finish_front(problem, system, passive, points, t_start, e0)
