"""Peak forces of the UTFSM MR-damper records, group by group and half by half.

The data check behind the leave-one-group-out results (benchmarks/README.md,
identification section). For every record of ``identification/utfsm_mr_damper.toml``
it prints the stroke amplitude, the peak velocity and the largest and smallest force
in the first and in the second half of the record, then, for the two 25 mm groups
(the same stroke at 0.5 Hz and 0.25 Hz: the same hysteresis path, only the velocity
halves), the change of the peak force per current. In the modified Bouc–Wen model
(SCIENCE.md §5) the hysteretic state z follows the stroke, not the time, so on the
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

import numpy as np

STUDY = Path(__file__).resolve().parent / "utfsm_mr_damper.toml"
FIT = Path(__file__).resolve().parents[1] / "data" / "actuators" / "utfsm_mr_damper.json"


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
    from workbench.identify.records import (
        load_installed_fit,
        load_records,
        load_study,
        record_substeps,
        simulate_force,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data-root", default=None, help="folder of the UTFSM records")
    args = ap.parse_args(argv)
    try:
        study = load_study(STUDY, args.data_root)
        if not study.data_root.is_dir():
            raise InputError(
                f"data root {study.data_root} is not a folder; expected the UTFSM records "
                "(give it with --data-root DIR)",
                str(STUDY),
            )
        records = load_records(study)
        fit = load_installed_fit(FIT)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(
        f"{'record':<22} {'stroke mm':>9} {'v max mm/s':>10} "
        f"{'F max 1st/2nd half N':>21} {'F min 1st/2nd half N':>21}"
    )
    p = fit.parameter_vector(fit.values)
    steps = [record_substeps(fit, r, study.options) for r in records]
    fixed = {"k0": 0.0} if fit.values.get("k0") == 0.0 else None
    modelled = simulate_force(fit, p, records, steps, fixed=fixed)
    peak: dict[tuple[str, float], tuple[float, float]] = {}
    for r, f in zip(records, modelled, strict=True):
        h = len(r.force) // 2
        first, second = r.force[:h], r.force[h:]
        suffix = f"{r.current:g}".replace(".", "x") + "A.txt"  # e.g. 25mm0x5Hz0x75A.txt
        group = r.file[: -len(suffix)] if r.file.endswith(suffix) else r.file
        peak[(group, r.current)] = (float(np.max(np.abs(r.force))), float(np.max(np.abs(f))))
        print(
            f"{r.file:<22} {np.ptp(r.x) / 2 * 1e3:9.1f} {np.max(np.abs(r.v)) * 1e3:10.1f} "
            f"{first.max():10.0f} {second.max():10.0f} {first.min():10.0f} {second.min():10.0f}"
        )
    print("peak |F| at 25 mm: 0.5 Hz against 0.25 Hz (the velocity doubles, same stroke)")
    print(
        f"  {'current A':>9} {'0.25 Hz N':>10} {'0.5 Hz N':>9} {'change N':>9} "
        f"{'fitted model: change N':>23}"
    )
    for i in sorted({c for (_, c) in peak}):
        lo, hi = peak.get(("25mm0x25Hz", i)), peak.get(("25mm0x5Hz", i))
        if lo is not None and hi is not None:
            print(
                f"  {i:9.2f} {lo[0]:10.0f} {hi[0]:9.0f} {hi[0] - lo[0]:+9.0f} "
                f"{hi[1] - lo[1]:+23.0f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
