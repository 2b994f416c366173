"""The result store of a sweep, its summary and the gathered table and figure."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.outputs import write_figure, write_text
from workbench.sweep.sweepfile import EVALUATE_COLUMNS, PARETO_COLUMNS, Job, Sweep


def _write_atomic(path: Path, obj: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write_text(tmp, json.dumps(obj, indent=1, allow_nan=False, default=str) + "\n")
    os.replace(tmp, path)


def _read_record(path: Path, key: str) -> dict[str, Any] | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return record if isinstance(record, dict) and record.get("key") == key else None


@dataclass(frozen=True)
class SweepResult:
    """What a sweep run did and gathered.

    Attributes
    ----------
    name
        The sweep's name.
    out
        Its output folder.
    kind
        ``"evaluate"`` or ``"pareto"``.
    jobs
        Number of jobs of the sweep.
    computed
        Keys of the jobs computed by this run.
    reused
        Keys of the jobs whose finished records were already there.
    failed
        ``(key, label, reason)`` of every failed job.
    executor
        ``"local"``, ``"dask"`` or ``"serial"``.
    workers
        Worker processes used (0 for ``serial``; for an existing Dask cluster, its own).
    seconds
        Wall time of the run, s.
    files
        What was written (``table_csv``, ``table_parquet``, ``timings``, ``failures``,
        ``figure``, ``summary``).
    table
        The tidy table: one row per point, with its job's parameters.
    timings
        One row per job: seconds, worker, start and end.
    """

    name: str
    out: Path
    kind: str
    jobs: int
    computed: tuple[str, ...]
    reused: tuple[str, ...]
    failed: tuple[tuple[str, str, str], ...]
    executor: str
    workers: int
    seconds: float
    files: dict[str, str]
    table: Any = field(repr=False)
    timings: Any = field(repr=False)

    @property
    def ok(self) -> bool:
        """Whether every job finished without failure."""
        return not self.failed

    def to_frame(self):
        """The tidy table (a copy): one row per point with its job's parameters."""
        return self.table.copy()

    def to_json(self) -> dict[str, Any]:
        """Plain summary (the CLI's ``--json`` object)."""
        return {
            "sweep": self.name,
            "out": str(self.out),
            "kind": self.kind,
            "jobs": self.jobs,
            "computed": len(self.computed),
            "reused": len(self.reused),
            "failed": [{"job": k, "label": lab, "reason": r} for k, lab, r in self.failed],
            "rows": int(len(self.table)),
            "executor": self.executor,
            "workers": self.workers,
            "seconds": self.seconds,
            "files": self.files,
        }


def _gather(jobs: list[Job], records: dict[str, dict[str, Any]], kind: str, axes: list[str]):
    columns = ["job", "kind", *axes, "system"]
    point_cols = list(EVALUATE_COLUMNS if kind == "evaluate" else PARETO_COLUMNS)
    rows = []
    extra: list[str] = []  # another controller structure's parameters (pareto rows)
    for job in jobs:
        rec = records.get(job.key)
        if rec is None:
            continue
        head = {"job": job.key, "kind": job.kind} | {k: job.params[k] for k in axes}
        head["system"] = job.system
        for r in rec.get("rows", []):
            extra += [c for c in r if c not in point_cols and c not in extra]
            rows.append(head | {c: r.get(c) for c in point_cols + extra})
    table = pd.DataFrame.from_records(rows, columns=columns + point_cols + extra)
    for col in extra:
        table[col] = pd.to_numeric(table[col]).astype("float64")
    for col in point_cols:  # one dtype per column, whichever jobs filled it
        if col in ("point", "end_stop_contacts", "nlp_iterations"):
            table[col] = pd.to_numeric(table[col]).astype("Int64")
        elif col not in ("status", "input_unit", "dominated"):
            table[col] = pd.to_numeric(table[col]).astype("float64")
    return table


def _fronts_figure(sweep: Sweep, table, path: Path) -> None:
    import matplotlib  # lazy: heavy, and only a finished sweep draws its figure

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [a.key for a in sweep.axes]
    systems = list(sweep.systems)
    fig, panels = plt.subplots(
        1, len(systems), figsize=(5.2 * len(systems), 4.2), squeeze=False, sharey=True
    )
    for ax, system in zip(panels[0], systems, strict=True):
        sub = table[table["system"] == system]
        groups = sub.groupby(axes, sort=False, dropna=False) if axes else [((), sub)]
        for j, (values, g) in enumerate(groups):
            values = values if isinstance(values, tuple) else (values,)
            label = ", ".join(f"{k.split('.')[-1]} {v}" for k, v in zip(axes, values, strict=True))
            colour = f"C{j % 10}"
            if sweep.kind == "pareto":
                ok = g[g["status"] == "optimal"].sort_values("travel")
                ax.plot(ok["travel"] * 1e3, ok["tfe"], "o-", ms=4, color=colour, label=label)
                passive = g[["passive_travel", "passive_tfe"]].dropna().head(1)
                if len(passive):
                    ax.plot(
                        passive["passive_travel"] * 1e3,
                        passive["passive_tfe"],
                        "s",
                        ms=6,
                        mfc="none",
                        color=colour,
                    )
            else:
                ok = g[g["status"] != "unstable"]
                ax.plot(ok["travel"] * 1e3, ok["tfe"], "o", ms=5, color=colour, label=label)
        ax.set_title(f"{system}" + (" (squares: passive)" if sweep.kind == "pareto" else ""))
        ax.set_xlabel("travel, mm")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    panels[0][0].set_ylabel("TFE (Wd-weighted rms ratio)")
    fig.suptitle(f"{sweep.name}: {sweep.kind} by variation")
    fig.tight_layout()
    write_figure(fig, path, dpi=120)
    plt.close(fig)


def _read_record_plain(path: Path) -> dict[str, Any]:
    try:
        obj = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    return obj if isinstance(obj, dict) else {}


def _dask_versions(executor: str) -> dict[str, str]:
    if executor != "dask":
        return {}
    return {"distributed": metadata.version("distributed")}
