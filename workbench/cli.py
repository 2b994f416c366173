"""Command line of the workbench: argument parsing only, no science.

Every command is a call into the Python API. With ``--json`` a command prints exactly
one JSON object on stdout and nothing else; progress and logs go to stderr. A user
mistake (a wrong file, key, unit or value) prints one line naming it and exits with
2, a solver failure exits with 1; neither prints a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import sys
from pathlib import Path
from typing import Any

from workbench.errors import InputError, WorkbenchError

__all__ = ["main", "build_parser", "DEFAULT_DESIGN"]

log = logging.getLogger("workbench")
REPO = Path(__file__).resolve().parents[1]
DEFAULT_DESIGN = Path("designs") / "seat_x_AT1x.toml"


def _default_design() -> Path:
    """The bundled default study: ``designs/seat_x_AT1x.toml`` of this checkout."""
    here = Path.cwd() / DEFAULT_DESIGN
    return here if here.is_file() else REPO / DEFAULT_DESIGN


def _print_json(obj: dict[str, Any]) -> None:
    """The one JSON object of ``--json`` on stdout (:func:`workbench.jsonsafe.json_text`)."""
    from workbench.jsonsafe import json_text

    sys.stdout.write(json_text(obj) + "\n")


def _lock(out: Path):
    """The lock of an output folder for this run (:class:`workbench.outputs.OutputLock`)."""
    from workbench.outputs import OutputLock

    return OutputLock(out)


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


# -- commands ------------------------------------------------------------------------------
def _read_gains_file(path: Path) -> list[tuple[float, float]]:
    import csv

    import pandas as pd

    from workbench.controller import check_gains

    if path.is_dir():
        raise InputError(f"gains file {path} is a folder; expected a CSV file")
    if not path.is_file():
        raise InputError(f"gains file {path} does not exist")
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"not a CSV table: {err}", str(path)) from None
    if rows:  # every row as many fields as the header: no field may shift into another
        width = len(rows[0])
        for i, row in enumerate(rows[1:], start=2):
            if row and len(row) != width:
                raise InputError(
                    f"line {i}: {len(row)} fields, the header {rows[0]} has {width}", str(path)
                )
    try:
        table = pd.read_csv(path, index_col=False)
    except (ValueError, pd.errors.ParserError) as err:
        raise InputError(f"not a CSV table: {err}", str(path)) from None
    missing = [c for c in ("k1", "k2") if c not in table.columns]
    if missing:
        raise InputError(
            f"missing column(s) {missing}; expected columns k1 (N/m) and k2 (N s/m), "
            f"found {list(table.columns)}",
            str(path),
        )
    values = table[["k1", "k2"]].apply(pd.to_numeric, errors="coerce")
    bad = values.index[values.isna().any(axis=1) | ~values.abs().lt(math.inf).all(axis=1)]
    if len(bad):
        raise InputError(f"line {int(bad[0]) + 2}: k1 and k2 must be finite numbers", str(path))
    if values.empty:
        raise InputError("no gain pairs in the file", str(path))
    pairs = [(float(a), float(b)) for a, b in values.itertuples(index=False)]
    for i, pair in enumerate(pairs, start=2):
        check_gains(pair, f"{path}: line {i}")
    return pairs


def cmd_evaluate(args: argparse.Namespace) -> int:
    from workbench.report import write_evaluation
    from workbench.studies import SYSTEMS, load_design

    if args.system not in SYSTEMS:
        raise InputError(f"--system {args.system!r} is not one of {list(SYSTEMS)}")
    if args.gains and args.gains_file:
        raise InputError("give --gains or --gains-file, not both")
    design = load_design(args.design)
    if args.system != "passive":
        design.system(args.system)  # the design has that system's section
    lock = _lock(Path(args.out)) if args.out else contextlib.nullcontext()
    with lock:
        return _evaluate(args, design, write_evaluation)


def _evaluate(args: argparse.Namespace, design: Any, write_evaluation: Any) -> int:
    if args.system == "passive" and (args.gains or args.gains_file):
        raise InputError("the passive seat has no controller: --gains needs a controlled system")
    if args.system != "passive" and not (args.gains or args.gains_file):
        raise InputError(f"system {args.system!r} needs --gains=K1,K2 or --gains-file F.csv")
    if args.gains_file:
        pairs = _read_gains_file(Path(args.gains_file))
        evaluator = design.gain_evaluator(args.system)
        results = []
        for i, (k1, k2) in enumerate(pairs, start=1):
            ev = evaluator(k1, k2)
            results.append(ev.to_json())
            log.info("  %d/%d k1 %.0f, k2 %.0f: %s", i, len(pairs), k1, k2, ev.status)
        doc = {"design": design.name, "system": args.system, "results": results}
        if args.out:
            from workbench.report import write_gain_table

            log.info("wrote %s", write_gain_table(doc, Path(args.out)))
        if args.json:
            _print_json(doc)
        else:
            print(f"{design.name}: {args.system}, {len(results)} gain pairs")
            for r in results:
                tfe = "-" if r["tfe"] is None else f"{r['tfe']:.3f}"
                tr = "-" if r["travel"] is None else f"{r['travel'] * 1e3:.2f} mm"
                print(
                    f"  k1 {r['k1']:>10.0f}  k2 {r['k2']:>9.0f}  TFE {tfe:>6}  travel {tr:>9}"
                    f"  {r['status']}"
                )
        return 0
    from workbench.controller import parse_gains

    gains = parse_gains(args.gains) if args.gains else (0.0, 0.0)
    log.info("evaluating %s, system %s", design.name, args.system)
    if args.system == "passive":
        sim = design.simulate("passive")
        summary = {"design": design.name} | sim.summary(design.suspension.travel_kind)
        warning = design.travel_warning(summary)
        if warning:
            log.warning("warning: %s", warning)
    else:
        evaluator = design.gain_evaluator(args.system)
        ev = evaluator(*gains, margins=True)
        sim = evaluator.simulate(*gains) if ev.status != "unstable" else None
        summary = {"design": design.name, "system": args.system} | ev.to_json()
        if sim is not None:
            extra = sim.summary(design.suspension.travel_kind)
            summary |= {
                k: extra[k]
                for k in ("aw_seat", "aw_base", "vdv_seat", "weighting", "anchors", "travel_kind")
            }
    if args.out and sim is not None:
        out = write_evaluation(design, sim, Path(args.out))
        log.info("wrote time series, summary.json and figures to %s", out)
    if args.json:
        _print_json(summary)
    else:
        print(
            f"{design.name}: {args.system} seat ({design.weighting}, "
            f"{design.body.anchors} anchors)"
            + (f", k1 {gains[0]:g} N/m, k2 {gains[1]:g} N s/m" if args.system != "passive" else "")
        )
        if summary.get("tfe") is None:
            print(f"status: {summary.get('status')} (no metrics)")
            return 0
        rows = [
            ("TFE", f"{summary['tfe']:.3f}"),
            ("travel max", f"{summary['travel_max'] * 1e3:.2f} mm"),
            ("travel rms", f"{summary['travel_rms'] * 1e3:.2f} mm"),
            ("end-stop contacts", str(summary["end_stop_contacts"])),
        ]
        if "status" in summary:
            rows.append(("status", str(summary["status"])))
        if "aw_seat" in summary:
            rows.insert(
                3, ("a_w seat / base", f"{summary['aw_seat']:.3f} / {summary['aw_base']:.3f} m/s²")
            )
        print(_table(rows))
    return 0


def cmd_pareto(args: argparse.Namespace) -> int:
    from workbench.report import write_front
    from workbench.studies import load_design

    if args.check_grid is not None and args.check_grid < 2:  # refused before the trace
        raise InputError(f"--check-grid {args.check_grid}: expected at least 2 points per gain")
    if getattr(args, "robust", None):
        if args.check_grid is not None:
            raise InputError("--check-grid checks one design's front: it does not go with --robust")
        if args.idealisations:
            raise InputError("--idealisations traces one design's fronts: not with --robust")
        if args.epsilon is not None:
            raise InputError("--epsilon solves one design's NLP: not with --robust")
        from workbench.robust import cmd_robust

        return cmd_robust(args)
    epsilons = _epsilons(args.epsilon) if args.epsilon is not None else None
    design = load_design(args.design)
    if args.system == "passive" and args.idealisations:
        raise InputError("--idealisations: the passive seat has no control loop to idealise")
    if epsilons is not None and args.idealisations:
        raise InputError("--idealisations traces whole fronts: not with --epsilon")
    design.settings_of(args.system)  # a passive seat without [passive] design_bounds: exit 2
    args.epsilons = epsilons
    out = Path(args.out) if args.out else Path("results") / design.name
    with _lock(out):
        return _pareto(args, design, out, write_front)


def _epsilons(text: str) -> list[float]:
    """``--epsilon E1,E2,...``: travel limits in m, each > 0."""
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


def _pareto(args: argparse.Namespace, design: Any, out: Path, write_front: Any) -> int:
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
    )
    tag = f"{args.system}_epsilon" if getattr(args, "epsilons", None) else None
    path = write_front(design, front, out, tag)
    log.info("wrote %s (%.0f s, %d model evaluations)", path, front.seconds, front.evaluations)
    variants = None
    if args.idealisations:
        from workbench.idealisations import VARIANTS, trace_variants, write_variants

        variants = {"real loop": front} | trace_variants(
            design, args.system, progress=log.info, skip=("real loop",), **overrides
        )
        variants = {name: variants[name] for name in VARIANTS}
        log.info("wrote %s", write_variants(design, args.system, variants, out))
    check = None
    if args.check_grid is not None:
        from workbench.report import write_grid_check
        from workbench.verify import grid_check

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
    if args.json:
        js = front.to_json()
        if check is not None:
            js["grid_check"] = {k: v for k, v in check.to_json().items() if k != "grid"}
        if variants is not None:
            js["idealisations"] = {k: v.to_json() for k, v in variants.items()}
        _print_json(js)
    else:
        print(f"{design.name}: {args.system} front ({design.suspension.travel_kind} travel)")
        units = problem.space.units()
        for p in front.points:
            if p.status == "optimal":
                named = "  ".join(f"{k} {v:>9.0f} {units[k]}" for k, v in p.parameters.items())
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
    failed = [p for p in front.points if p.status != "optimal"]
    if check is not None and not check.passed:
        log.error("the grid check found front points beaten by more than 1 %% in TFE")
        return 1
    return 1 if len(failed) == len(front.points) else 0


def cmd_compare(args: argparse.Namespace) -> int:
    from workbench.compare import write_run_report
    from workbench.pipeline import stored_or_traced_fronts
    from workbench.studies import load_design

    design = load_design(args.design)
    out = Path(args.out) if args.out else Path("results") / design.name
    if args.point is not None:  # refused before any front is traced
        counts = {s: spec.settings.points for s, spec in design.systems.items()}
        if args.point < 1 or any(args.point > n for n in counts.values()):
            raise InputError(
                f"--point {args.point}: the fronts have points 1..{min(counts.values())} "
                f"({', '.join(f'{s} {n}' for s, n in counts.items())})"
            )
    with _lock(out):
        passive = design.simulate("passive").summary(design.suspension.travel_kind)
        warning = design.travel_warning(passive)
        if warning:
            log.warning("warning: %s", warning)
        fronts = stored_or_traced_fronts(design, out, refresh=args.refresh)
        result = write_run_report(design, passive, fronts, out, point=args.point)
    log.info("report: %s", result["report"])
    if args.json:
        _print_json({k: v for k, v in result.items() if k != "report"})
    else:
        print(f"{design.name}: Table 1 (travel {design.suspension.travel_kind} |q1 - qs|)")
        for name, r in result["systems"].items():
            at = (
                f"  point {r['point']}, k1 {r['k1']:.0f} N/m, k2 {r['k2']:.0f} N s/m"
                if ("point" in r)
                else ""
            )
            print(f"  {name:<12} TFE {r['tfe']:.3f}  travel {r['travel'] * 1e3:6.2f} mm{at}")
        print(f"report: {result['report']}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from workbench.pipeline import run_design
    from workbench.studies import load_design

    path = Path(args.design) if args.design else _default_design()
    design = load_design(path)
    out = Path(args.out) if args.out else Path("results") / design.name
    data_root = Path(args.data_root) if args.data_root else None
    if data_root is not None and not args.refit:
        raise InputError("--data-root is for --refit (the measured data of a fresh fit)")
    with _lock(out):  # one lock for the run: its worker processes write under it
        result = run_design(design, out, refit=args.refit, data_root=data_root)
    if args.json:
        _print_json(result)
    else:
        print(f"report: {out / 'report.md'}")
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    from workbench.identify import identify_study, install_fit
    from workbench.outputs import safe_stem

    study = Path(args.study)
    if args.force and not args.install:
        raise InputError("--force goes with --install (it replaces an installed fit)")
    if args.install:  # a link where the fit would go is refused before the fit, not after
        for folder in ("actuators", "bodies"):
            target = REPO / "data" / folder / f"{study.stem}.json"
            if target.is_symlink():
                raise InputError(
                    f"{target} is a symbolic link: --install never writes through one; "
                    "remove the link first"
                )
    out = Path(args.out) if args.out else Path("results") / safe_stem(study.stem)
    data_root = Path(args.data_root) if args.data_root else None
    with _lock(out):
        return _identify(args, study, out, data_root, identify_study, install_fit)


def _identify(args, study, out, data_root, identify_study, install_fit) -> int:
    result = identify_study(study, data_root=data_root, out=out, progress=log.info)
    log.info("wrote the fit to %s", out)
    from workbench.identify.apparent_mass import ApparentMassResult

    if isinstance(result, ApparentMassResult):
        return _identify_body(args, study, out, result)
    if args.install:
        if not result.converged:
            raise InputError("--install refused: the fit did not converge", str(study))
        target = install_fit(result, REPO / "data" / "actuators", force=args.force)
        log.info("installed the fit as %s (the designs now use it)", target)
    if args.json:
        _print_json(result.to_json())
    else:
        js = result.to_json()
        print(f"{study.stem}: model {js['model']}, status {js['status']}")
        if js.get("kind") == "model_choice":  # one line per candidate
            print(f"  chosen ({js['criterion']}): {js['chosen']}")
            for line in result.summary_lines():
                print(line)
        else:
            for rec in js["records"]:
                print(f"  {rec['file']:<28} {rec['role']:<9} NRMSE {rec['nrmse']:.4f}")
        print(f"results: {out}")
    if not result.converged:
        log.error("the fit did not converge (status %s); partial result written", result.status)
        return 1
    return 0


def _identify_body(args: argparse.Namespace, study: Path, out: Path, result: Any) -> int:
    """The end of ``identify`` for a body fitted to an apparent-mass curve."""
    from workbench.identify.apparent_mass import install_body

    if args.install:  # install_body refuses a fit that did not converge or is undetermined
        target = install_body(result, REPO / "data" / "bodies", force=args.force)
        log.info("installed the body as %s (a design names it in [body] preset_file)", target)
    if args.json:
        _print_json(result.to_json())
    else:
        st = result.study
        print(f"{study.stem}: body {st.body_source} fitted to {st.curve}, status {result.status}")
        for p in result.parameters:
            if p.free:
                print(f"  {p.name:<4} {p.value:>12.5g} +- {p.standard_error:<10.3g} {p.unit}")
        print(f"  NRMSE magnitude {result.nrmse_magnitude:.4f}, phase {result.nrmse_phase:.4f}")
        print(f"results: {out}")
    if not result.converged:
        log.error("the fit did not converge (status %s); partial result written", result.status)
        return 1
    return 0


# -- parser --------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``workbench`` command."""
    parser = argparse.ArgumentParser(
        prog="workbench",
        description="Design semi-active and active seat suspensions: ISO 2631-1 evaluation, "
        "actuator identification, Pareto fronts.",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("evaluate", help="simulate a design and print TFE and travel")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument("--system", default="passive", help="system to evaluate (default: passive)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", help="also write time series, summary.json and figures here")
    p.add_argument("--gains", help="K1,K2: gains of the controlled system (N/m, N s/m)")
    p.add_argument("--gains-file", help="CSV with columns k1, k2: evaluate every pair")
    p.set_defaults(func=cmd_evaluate)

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
    p.add_argument("--starts", type=int, help="override the random starts per anchor")
    p.add_argument(
        "--check-grid",
        type=int,
        metavar="N",
        help="afterwards, check the front against an N x N grid of gains over the bounds "
        "on the exact model (N^2 evaluations; fails if a point is beaten by > 1 %% in TFE)",
    )
    p.add_argument(
        "--idealisations",
        action="store_true",
        help="also trace the front with each idealisation of the loop put back (ideal "
        "velocity; no delay; the abscissa margin): idealisations_<system>.json/.csv/.png",
    )
    from workbench.robust import add_robust_arguments

    add_robust_arguments(p)
    p.set_defaults(func=cmd_pareto)

    p = sub.add_parser("compare", help="passive, semi-active, active and LQ side by side")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument("--point", type=int, help="front point to compare (default: the softest)")
    p.add_argument("--out", help="output folder (default: results/<design>/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--refresh", action="store_true", help="trace the fronts again even where stored ones exist"
    )
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("run", help="the whole chain for a design (default: the bundled study)")
    p.add_argument("design", nargs="?", help=f"design study (default: {DEFAULT_DESIGN})")
    p.add_argument("--out", help="output folder (default: results/<design>/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--refit",
        action="store_true",
        help="identify the design's actuators afresh from the measured data (their studies in "
        "identification/) and use those fits for this run only (written to <out>/refit/)",
    )
    p.add_argument(
        "--data-root", help="with --refit: folder of the measured data (default: the studies')"
    )
    p.set_defaults(func=cmd_run)

    from workbench.export import add_export_command
    from workbench.sweep import add_sweep_command

    add_export_command(sub)
    add_sweep_command(sub)

    p = sub.add_parser("identify", help="fit a control element to measured data")
    p.add_argument("study", help="identification study (TOML)")
    p.add_argument("--data-root", help="folder of the measured files (overrides the study's)")
    p.add_argument("--out", help="output folder (default: results/<study>/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--install",
        action="store_true",
        help="also copy the fitted parameters into data/actuators/ (a body fit: "
        "data/bodies/), where designs read them",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="with --install: replace an installed fit of the same name that differs",
    )
    p.set_defaults(func=cmd_identify)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``workbench`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("workbench: %(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(logging.WARNING if args.quiet else logging.INFO)
    log.propagate = False
    try:
        return int(args.func(args) or 0)
    except WorkbenchError as err:
        print(f"workbench: error: {err}", file=sys.stderr)
        return err.exit_code
    except OSError as err:  # a file the user named cannot be read or written
        where = f" {err.filename}" if err.filename else ""
        print(f"workbench: error:{where}: {err.strerror or err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("workbench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
