"""``workbench pareto``: trace the Pareto front of TFE against travel (or a robust one)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from workbench.cli.common import log, output_lock, print_json
from workbench.errors import InputError
from workbench.idealisations import VARIANTS, trace_variants, write_variants
from workbench.pareto.points_log import PointsLog, points_path
from workbench.report import write_front, write_grid_check
from workbench.robust import OBJECTIVES, RobustProblem
from workbench.robust_front import parse_robust
from workbench.robust_report import own_fronts, write_robust_report
from workbench.studies import load_design
from workbench.verify import grid_check, random_check

__all__ = ["add_parser", "add_robust_arguments", "cmd_pareto", "cmd_robust", "parse_epsilons"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``workbench pareto`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``pareto`` subparser.
    """
    p = sub.add_parser("pareto", help="trace the Pareto front of TFE against travel")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument(
        "--system",
        required=True,
        help="semi-active, active, ideal, or passive (the seat's own front over its "
        "[passive] design_bounds)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", help="output folder (default: results/<design>/)")
    p.add_argument(
        "--epsilon",
        metavar="E1,E2,...",
        help="solve the front's NLP at these travel limits (m) instead of the anchors and "
        "the even spread",
    )
    p.add_argument(
        "--method",
        choices=["single-shooting", "multiple-shooting"],
        help="transcription of the NLP (default: the design's)",
    )
    p.add_argument("--points", type=int, help="override the number of points")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the front from the points already written to --out's "
        "points_<system>.jsonl (with --epsilon: points_<system>_epsilon.jsonl; same design "
        "file, system, settings and ε); the result equals an uninterrupted run",
    )
    p.add_argument("--starts", type=int, help="override the random starts per anchor")
    p.add_argument(
        "--check-grid",
        type=int,
        metavar="N",
        help="afterwards, check the front against an N x N grid of gains over the bounds "
        "on the exact model (N^2 evaluations; fails if a point is beaten by > 1 %% in TFE); "
        "two decision variables only",
    )
    p.add_argument(
        "--check-random",
        type=int,
        metavar="N",
        help="afterwards, check the front against N seeded exact evaluations sampled in its "
        "decision box (any number of variables; fails if a point is beaten by > 1 %% in TFE)",
    )
    p.add_argument(
        "--idealisations",
        action="store_true",
        help="also trace the front with each idealisation of the loop put back (ideal "
        "velocity; no delay; the abscissa margin): idealisations_<system>.json/.csv/.png",
    )
    add_robust_arguments(p)
    p.set_defaults(func=cmd_pareto)
    return p


def add_robust_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--robust masses=…`` and ``--robust-objective`` to the ``pareto`` subparser.

    Parameters
    ----------
    parser
        The ``pareto`` subparser of the CLI.
    """
    parser.add_argument(
        "--robust",
        metavar="masses=M1,M2,...",
        help="one front for several occupants (kg): the worst (or mean) TFE over them, "
        "with the travel limit and the margin kept in every one",
    )
    parser.add_argument(
        "--robust-objective",
        choices=OBJECTIVES,
        default="worst",
        help="what the robust front minimises over the occupants (default: worst)",
    )
    parser.add_argument(
        "--no-own-fronts",
        action="store_true",
        help="with --robust: do not trace each occupant's own front for the report",
    )


def cmd_pareto(args: argparse.Namespace) -> int:
    """``workbench pareto DESIGN --system S``: trace, write and print the front.

    Parameters
    ----------
    args
        The parsed ``pareto`` arguments.

    Returns
    -------
    int
        0; 1 when no point is optimal or the grid check finds a point beaten.
    """
    if args.check_grid is not None and args.check_grid < 2:  # refused before the trace
        raise InputError(f"--check-grid {args.check_grid}: expected at least 2 points per gain")
    if args.check_random is not None and args.check_random < 1:
        raise InputError(f"--check-random {args.check_random}: expected at least 1 sample")
    if args.check_grid is not None and args.check_random is not None:
        raise InputError("give --check-grid or --check-random, not both")
    if getattr(args, "robust", None):
        if args.check_grid is not None:
            raise InputError("--check-grid checks one design's front: it does not go with --robust")
        if args.check_random is not None:
            raise InputError(
                "--check-random checks one design's front: it does not go with --robust"
            )
        if args.idealisations:
            raise InputError("--idealisations traces one design's fronts: not with --robust")
        if args.epsilon is not None:
            raise InputError("--epsilon solves one design's NLP: not with --robust")
        if getattr(args, "resume", False):
            raise InputError("--resume continues one design's front: not with --robust")
        return cmd_robust(args)
    epsilons = parse_epsilons(args.epsilon) if args.epsilon is not None else None
    design = load_design(args.design)
    if args.system == "passive" and args.idealisations:
        raise InputError("--idealisations: the passive seat has no control loop to idealise")
    if epsilons is not None and args.idealisations:
        raise InputError("--idealisations traces whole fronts: not with --epsilon")
    names = list(design.settings_of(args.system).bounds)  # passive without design_bounds: 2
    if args.check_grid is not None and len(names) > 2:
        raise InputError(
            f"--check-grid: the {args.system} front varies {len(names)} decision variables "
            f"({', '.join(names)}); the grid check covers two: use --check-random N"
        )
    args.epsilons = epsilons
    out = Path(args.out) if args.out else Path("results") / design.name
    with output_lock(out):
        return _pareto(args, design, out)


def parse_epsilons(text: str) -> list[float]:
    """``--epsilon E1,E2,...``: travel limits in m, each > 0.

    Parameters
    ----------
    text
        The option's value, limits in m separated by commas.

    Returns
    -------
    list of float
        The travel limits, m.

    Raises
    ------
    InputError
        Not numbers, not positive, or apparently in mm (a value over 1 m).
    """
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(
            f"--epsilon {text!r}: expected travel limits in m separated by commas, e.g. "
            "0.004,0.00647"
        ) from None
    bad = [v for v in values if not (math.isfinite(v) and v > 0)]
    if not values or bad:
        raise InputError(f"--epsilon {text!r}: expected travel limits > 0 in m (not {bad})")
    if max(values) > 1.0:
        raise InputError(
            f"--epsilon {text!r}: {max(values):g} m of travel; the values are in metres "
            "(6.47 mm is 0.00647)"
        )
    return values


def _pareto(args: argparse.Namespace, design: Any, out: Path) -> int:
    """The trace, checks and files of :func:`cmd_pareto`, under the output folder's lock."""
    overrides = {}
    if args.points is not None:
        overrides["points"] = args.points
    if args.starts is not None:
        overrides["starts"] = args.starts
    problem = design.pareto_problem(
        args.system,
        progress=log.info,
        transcription=args.method.replace("-", "_") if args.method else None,
        **overrides,
    )
    log.info(
        "%s: %s front, %d points, %s",
        design.name,
        args.system,
        problem.settings.points,
        problem.settings.transcription,
    )
    passive = design.simulate("passive").summary(design.suspension.travel_kind)
    warning = design.travel_warning(passive)
    if warning:
        log.warning("warning: %s", warning)
    front = problem.trace(
        args.system,
        passive={k: passive[k] for k in ("tfe", "travel", "travel_rms")},
        epsilons=getattr(args, "epsilons", None),
        points_log=_points_log(args, design, problem, out),
    )
    tag = f"{args.system}_epsilon" if getattr(args, "epsilons", None) else None
    path = write_front(design, front, out, tag)
    log.info("wrote %s (%.0f s, %d model evaluations)", path, front.seconds, front.evaluations)
    variants = None
    if args.idealisations:
        variants = {"real loop": front} | trace_variants(
            design, args.system, progress=log.info, skip=("real loop",), **overrides
        )
        variants = {name: variants[name] for name in VARIANTS}
        log.info("wrote %s", write_variants(design, args.system, variants, out))
    check = _grid_check(args, design, problem, front, out)
    if args.json:
        js = front.to_json()
        if check is not None:
            key = "random_check" if args.check_random is not None else "grid_check"
            js[key] = {k: v for k, v in check.to_json().items() if k != "grid"}
        if variants is not None:
            js["idealisations"] = {k: v.to_json() for k, v in variants.items()}
        print_json(js)
    else:
        _print_front(design, args.system, problem, front, check, path)
    failed = [p for p in front.points if p.status != "optimal"]
    if check is not None and not check.passed:
        log.error("the check found front points beaten by more than 1 %% in TFE")
        return 1
    return 1 if len(failed) == len(front.points) else 0


def _points_log(args: argparse.Namespace, design: Any, problem: Any, out: Path) -> Any:
    """The trace's points file (``--resume``: read back and checked); for ``--epsilon``
    ``points_<S>_epsilon.jsonl``, its header holding the ε."""
    epsilons = getattr(args, "epsilons", None)
    header = PointsLog.make_header(
        design.name, args.system, Path(design.path).read_bytes(), problem.settings, epsilons
    )
    path = points_path(out, args.system if epsilons is None else f"{args.system}_epsilon")
    if getattr(args, "resume", False):
        log_ = PointsLog.resume(path, header)
        log.info("resuming from %s: %d points finished", path, len(log_.entries))
        return log_
    log.info("each finished point is written to %s", path)
    return PointsLog.begin(path, header)


def _grid_check(args: argparse.Namespace, design: Any, problem: Any, front: Any, out: Path) -> Any:
    """``--check-grid N``: the front against an N x N grid of gains, written (``--check-random
    N``: against N seeded samples); or ``None``."""
    if args.check_random is not None:
        check = random_check(problem, front, args.check_random, problem.settings.seed, log.info)
        cpath = write_grid_check(design, front, check, out, kind="random_check")
        log.info(
            "random check (%d samples, %d ok): %s; wrote %s",
            check.n,
            check.ok_count,
            "no point beaten by more than 1 %" if check.passed else "POINTS BEATEN",
            cpath,
        )
        return check
    if args.check_grid is None:
        return None
    check = grid_check(problem, front, args.check_grid, progress=log.info)
    cpath = write_grid_check(design, front, check, out)
    log.info(
        "grid check (%d x %d, %d ok pairs): %s; wrote %s",
        check.n,
        check.n,
        check.ok_count,
        "no point beaten by more than 1 %" if check.passed else "POINTS BEATEN",
        cpath,
    )
    return check


def _print_front(
    design: Any, system: str, problem: Any, front: Any, check: Any, path: Path
) -> None:
    """The text form of a front (and its grid check)."""
    print(f"{design.name}: {system} front ({design.suspension.travel_kind} travel)")
    units = problem.space.units()
    for p in front.points:
        if p.status == "optimal":
            named = "  ".join(
                f"{k} {v:>9.0f} {units[k]}"
                if k in ("k1", "k2", "cs", "ds")
                else f"{k} {v:>9.4g} {units[k]}"
                for k, v in p.parameters.items()
            )
            print(f"  {p.point:>2}  TFE {p.tfe:.3f}  travel {p.travel * 1e3:6.2f} mm  {named}")
        else:
            print(f"  {p.point:>2}  {p.status}")
    if check is not None:
        for c in check.points:
            best = "–" if c.best_grid_tfe is None else f"{c.best_grid_tfe:.4f}"
            adv = "" if c.advantage is None else f" ({c.advantage * 100:+.2f} %)"
            flag = "  BEATEN" if c.beaten else ""
            print(f"  grid check {c.point:>2}: best grid TFE, no more travel {best}{adv}{flag}")
    print(f"results: {path}")


def cmd_robust(args: argparse.Namespace) -> int:
    """``workbench pareto DESIGN --system S --robust masses=…``: trace and write the front.

    Parameters
    ----------
    args
        The ``pareto`` arguments (``design``, ``system``, ``robust``, ``robust_objective``,
        ``points``, ``starts``, ``out``, ``json``).

    Returns
    -------
    int
        0, or 1 when no point of the front is optimal.
    """
    masses = parse_robust(args.robust)
    design = load_design(args.design)
    if args.system == "passive":
        raise InputError("the passive seat has no gains: --system must be a controlled system")
    # an override of 0 is kept (and refused by the settings), not dropped
    overrides = {k: getattr(args, k) for k in ("points", "starts") if getattr(args, k) is not None}
    problem = RobustProblem(
        design, args.system, masses, args.robust_objective, progress=log.info, **overrides
    )
    log.info(
        "%s: robust %s front over %s kg (%s TFE), %d points",
        design.name,
        args.system,
        ", ".join(f"{m:g}" for m in masses),
        args.robust_objective,
        problem.settings.points,
    )
    out = Path(args.out) if args.out else Path("results") / design.name
    with output_lock(out):
        return _robust_run(args, design, problem, masses, out)


def _robust_run(args: argparse.Namespace, design: Any, problem: Any, masses: Any, out: Path) -> int:
    """The trace and the files of :func:`cmd_robust`, under the output folder's lock."""
    front = problem.trace()
    path = front.write(out)
    log.info("wrote %s (%.0f s)", path, front.seconds)
    if not getattr(args, "no_own_fronts", False):
        log.info("each occupant's own front, for the comparison")
        own = own_fronts(problem, progress=log.info)
        report = write_robust_report(design, front, own, out)
        log.info("report: %s", report)
    if args.json:
        print_json(front.to_json())
    else:
        print(f"{design.name}: robust {args.system} front over {list(masses)} kg")
        for p in front.points:
            if p.status == "optimal":
                print(
                    f"  {p.point:>2}  {front.objective} TFE {p.objective:.3f}  worst travel "
                    f"{p.travel * 1e3:6.2f} mm  k1 {p.k1:>9.0f} N/m  k2 {p.k2:>8.0f} N s/m"
                )
            else:
                print(f"  {p.point:>2}  {p.status}")
        print(f"results: {path}")
    return 0 if any(p.status == "optimal" for p in front.points) else 1
