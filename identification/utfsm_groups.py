"""Peak forces of the UTFSM MR-damper records, group by group and half by half.

The data check behind the leave-one-group-out results (benchmarks/README.md,
identification section). For every record of ``identification/utfsm_mr_damper.toml``
it prints the stroke amplitude, the peak velocity and the largest and smallest force
in the first and in the second half of the record, then, for the two 25 mm groups
(the same stroke at 0.5 Hz and 0.25 Hz: the same hysteresis path, only the velocity
halves), the change of the peak force per current. In the modified Bouc–Wen model
(docs/science.md §5) the hysteretic state z follows the stroke, not the time, so on the
saturated branch that change is the viscous part alone, about c0 c1/(c0 + c1) times the
velocity change: it grows with the current wherever c0(i) and c1(i) do (the published
laws and the studies' linear ones). The last column shows that change for the fitted
damper the designs use (``data/actuators/utfsm_mr_damper.json``), simulated along the
same records as the fit is (from y(0) = x(0), z(0) = 0).

Run: ``python identification/utfsm_groups.py [--data-root DIR]`` (default the
study's ``data_root``, ``../shared/data/mr_damper_utfsm``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

STUDY = Path(__file__).resolve().parent / "utfsm_mr_damper.toml"
FIT = Path(__file__).resolve().parents[1] / "data" / "actuators" / "utfsm_mr_damper.json"


def group_of(file: str, current: float) -> str:
    """The test group of a UTFSM record file: its name without the current suffix.

    ``25mm0x5Hz0x75A.txt`` at 0.75 A -> ``25mm0x5Hz`` (the source writes the decimal
    point as ``x``); a name without that suffix is returned whole.
    """
    suffix = f"{current:g}".replace(".", "x") + "A.txt"
    return file[: -len(suffix)] if file.endswith(suffix) else file


def peak_forces(data_root: str | Path | None = None) -> list[dict[str, Any]]:
    """Peak forces of every record of the study, measured and fitted.

    Parameters
    ----------
    data_root
        Folder of the UTFSM records (default the study's ``data_root``).

    Returns
    -------
    list of dict
        Per record: ``file``, ``group``, ``current`` (A), ``stroke`` (half the range of
        x, m), ``v_max`` (m/s), ``first`` and ``second`` (largest and smallest force of
        each half record, N, as ``(max, min)``), ``peak`` (largest |F| measured, N) and
        ``peak_model`` (largest |F| of the installed fit simulated along the record
        from y(0) = x(0), z(0) = 0, N).

    Raises
    ------
    InputError
        When the study, a record or the installed fit cannot be read, or the data root
        is not a folder.
    """
    from workbench.errors import InputError
    from workbench.identify.records import (
        load_installed_fit,
        load_records,
        load_study,
        record_substeps,
        simulate_force,
    )

    study = load_study(STUDY, data_root)
    if not study.data_root.is_dir():
        raise InputError(
            f"data root {study.data_root} is not a folder; expected the UTFSM records "
            "(give it with --data-root DIR)",
            str(STUDY),
        )
    records = load_records(study)
    fit = load_installed_fit(FIT)
    p = fit.parameter_vector(fit.values)
    steps = [record_substeps(fit, r, study.options) for r in records]
    fixed = {"k0": 0.0} if fit.values.get("k0") == 0.0 else None
    modelled = simulate_force(fit, p, records, steps, fixed=fixed)
    out = []
    for r, f in zip(records, modelled, strict=True):
        h = len(r.force) // 2
        first, second = r.force[:h], r.force[h:]
        out.append(
            {
                "file": r.file,
                "group": group_of(r.file, r.current),
                "current": r.current,
                "stroke": float(np.ptp(r.x) / 2),
                "v_max": float(np.max(np.abs(r.v))),
                "first": (float(first.max()), float(first.min())),
                "second": (float(second.max()), float(second.min())),
                "peak": float(np.max(np.abs(r.force))),
                "peak_model": float(np.max(np.abs(f))),
            }
        )
    return out


def velocity_changes(rows: list[dict[str, Any]]) -> list[tuple[float, ...]]:
    """Change of the peak force from 25 mm / 0.25 Hz to 25 mm / 0.5 Hz, per current.

    Returns ``(current A, peak at 0.25 Hz N, peak at 0.5 Hz N, measured change N,
    fitted model's change N)`` for every current both groups have, in increasing
    current.
    """
    peak = {(r["group"], r["current"]): r for r in rows}
    out = []
    for i in sorted({r["current"] for r in rows}):
        lo, hi = peak.get(("25mm0x25Hz", i)), peak.get(("25mm0x5Hz", i))
        if lo is not None and hi is not None:
            change = hi["peak"] - lo["peak"]
            out.append((i, lo["peak"], hi["peak"], change, hi["peak_model"] - lo["peak_model"]))
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the peak forces per record and half record, and the 25 mm groups' changes.

    Parameters
    ----------
    argv
        Command-line arguments (``--data-root DIR``: folder of the UTFSM records);
        ``None`` reads ``sys.argv``.

    Returns
    -------
    int
        Exit code: 0 when printed, 2 when the study, the records or the installed fit
        cannot be read (the message names the file or folder).
    """
    from workbench.errors import InputError

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data-root", default=None, help="folder of the UTFSM records")
    args = ap.parse_args(argv)
    try:
        rows = peak_forces(args.data_root)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(
        f"{'record':<22} {'stroke mm':>9} {'v max mm/s':>10} "
        f"{'F max 1st/2nd half N':>21} {'F min 1st/2nd half N':>21}"
    )
    for r in rows:
        print(
            f"{r['file']:<22} {r['stroke'] * 1e3:9.1f} {r['v_max'] * 1e3:10.1f} "
            f"{r['first'][0]:10.0f} {r['second'][0]:10.0f} "
            f"{r['first'][1]:10.0f} {r['second'][1]:10.0f}"
        )
    print("peak |F| at 25 mm: 0.5 Hz against 0.25 Hz (the velocity doubles, same stroke)")
    print(
        f"  {'current A':>9} {'0.25 Hz N':>10} {'0.5 Hz N':>9} {'change N':>9} "
        f"{'fitted model: change N':>23}"
    )
    for i, lo, hi, measured, model in velocity_changes(rows):
        print(f"  {i:9.2f} {lo:10.0f} {hi:9.0f} {measured:+9.0f} {model:+23.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
