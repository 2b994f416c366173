"""``workbench identify``: fit a control element (or a body) to measured data."""

from __future__ import annotations

import argparse
import signal
import threading
import time
from pathlib import Path
from typing import Any

from workbench.cli.common import REPO, log, output_lock, print_json
from workbench.errors import InputError
from workbench.identify import CHECKPOINT, identify_study, install_fit
from workbench.identify.apparent_mass import ApparentMassResult, install_body
from workbench.outputs import safe_stem

__all__ = ["add_parser", "cmd_identify"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``workbench identify`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``identify`` subparser.
    """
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
    return p


def cmd_identify(args: argparse.Namespace) -> int:
    """``workbench identify STUDY``: fit, write, and with ``--install`` install the fit.

    Parameters
    ----------
    args
        The parsed ``identify`` arguments.

    Returns
    -------
    int
        0; 1 when the fit did not converge (the partial result is written).
    """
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
    with output_lock(out):
        started = time.time()
        # a kill (SIGTERM) interrupts like Ctrl-C, so that the run says what it kept
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _interrupt) if main else None
        try:
            return _identify(args, study, out, data_root)
        except KeyboardInterrupt:
            kept = out / CHECKPOINT
            if kept.is_file() and kept.stat().st_mtime >= started:
                log.warning("interrupted: the fit Ipopt ended with is kept in %s", kept)
            else:
                log.warning("interrupted before Ipopt ended: no fit kept")
            raise
        finally:
            if main:
                signal.signal(signal.SIGTERM, previous)


def _interrupt(signum: int, frame: Any) -> None:
    """SIGTERM as an interrupt, so that a killed fit says what it kept.

    Parameters
    ----------
    signum
        The signal's number.
    frame
        The interrupted frame (unused).
    """
    raise KeyboardInterrupt


def _identify(args: argparse.Namespace, study: Path, out: Path, data_root: Path | None) -> int:
    """The fit and its output, under the output folder's lock."""
    result = identify_study(study, data_root=data_root, out=out, progress=log.info)
    log.info("wrote the fit to %s", out)
    if isinstance(result, ApparentMassResult):
        return _identify_body(args, study, out, result)
    if args.install:
        if not result.converged:
            raise InputError("--install refused: the fit did not converge", str(study))
        target = install_fit(result, REPO / "data" / "actuators", force=args.force)
        log.info("installed the fit as %s (the designs now use it)", target)
    js = result.to_json()
    flagged = _flagged_fit(result, js)
    if flagged is not None and js.get("kind") == "model_choice":  # the chosen fit's flags
        js |= {k: getattr(flagged, k) for k in ("fit_status", "at_bound", "poorly_determined")}
    if args.json:
        print_json(js)
    else:
        print(f"{study.stem}: model {js['model']}, status {js['status']}")
        if js.get("kind") == "model_choice":  # one line per candidate
            print(f"  chosen ({js['criterion']}): {js['chosen']}")
            for line in result.summary_lines():
                print(line)
        else:
            for rec in js["records"]:
                print(f"  {rec['file']:<28} {rec['role']:<9} NRMSE {rec['nrmse']:.4f}")
        if flagged is not None:
            print(f"  fit status: {flagged.fit_status}")
            for line in flagged.flag_lines():
                print(f"  {line}")
        print(f"results: {out}")
    if not result.converged:
        log.error("the fit did not converge (status %s); partial result written", result.status)
        return 1
    return 0


def _flagged_fit(result: Any, js: dict[str, Any]) -> Any:
    """The record fit whose flags (``at_bound``, ``poorly_determined``) are reported: the
    fit itself, a model choice's chosen candidate, or None (a force map, no choice)."""
    if js.get("kind") == "model_choice":
        return result.chosen_result()
    return result if "at_bound" in js else None


def _identify_body(args: argparse.Namespace, study: Path, out: Path, result: Any) -> int:
    """The end of ``identify`` for a body fitted to an apparent-mass curve."""
    if args.install:  # install_body refuses a fit that did not converge or is undetermined
        target = install_body(result, REPO / "data" / "bodies", force=args.force)
        log.info("installed the body as %s (a design names it in [body] preset_file)", target)
    if args.json:
        print_json(result.to_json())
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
