"""Design sweeps: one base design over lists of variations, on one machine or a Dask cluster.

A sweep file (``designs/sweeps/*.toml``) names a base design study, the kind of job
(``evaluate`` or ``pareto``), the systems, fixed changes (``[set]``) and variations
(``[vary]``) of any design key, e.g. the occupant mass (the body preset's own scaling:
m2, m3 and the body's springs and dampers in proportion to the mass, docs/science.md §1),
the excitation, the travel limit. Every combination of the variations is one job.

How a variation is applied
--------------------------
The base design's parsed TOML (:attr:`workbench.studies.Design.raw`) is copied and the
dotted keys are set (a table value is merged into the table it replaces). Inside the
worker, the varied document is written as TOML (:func:`toml_dumps`) to a scratch
folder, with the files it names made absolute against the base design's folder (so
that relative paths mean what they mean in the base design), and loaded by
:func:`workbench.studies.load_design`: it is validated exactly as a design file. A
value that the design refuses (a negative mass, an unknown key) fails that job, with
the reason, and no other. Nothing is written beside the base design.

Nothing lost, nothing done twice
--------------------------------
Each job is keyed by a hash of its fully resolved form: the varied design, the kind,
the system, the gains, the contents of every file the design names and the package
version (not the code itself: after changing the code, sweep into a fresh ``--out``
or delete its ``jobs/``). A finished job is written to ``<out>/jobs/<key>.json`` (atomically, by the
process that gathers the results) the moment it completes; a rerun of the same sweep
computes only the keys that are missing. Failed jobs are kept as such (``--retry-failed``
runs them again), except failures of the executor itself (a worker process that died
twice), which say nothing about the job and are retried by any rerun.

Executors
---------
``local`` (default): worker processes of this machine (spawned, one job at a time each;
a worker that dies is replaced and its job given once more). ``dask``: a
``dask.distributed`` LocalCluster on the loopback interface, or, with a scheduler
address, an existing Dask cluster (its workers must import this package and see the
design's files under the same paths). ``serial``: one job after another in this process.
Each job rebuilds its design inside the worker (CasADi objects do not pickle), from
plain data, so every executor computes the same numbers.

Results (``results/<sweep>/`` unless told otherwise): ``sweep.csv`` and
``sweep.parquet`` (one row per point, with its job's parameters; results only),
``timings.csv`` (seconds and worker per job), ``failures.csv``, ``fronts.png`` and
``summary.json``; what a job printed in a worker (solver warnings) goes to
``jobs/<key>.log``, not the terminal.

Modules: :mod:`~workbench.sweep.sweepfile` (the sweep file and its jobs),
:mod:`~workbench.sweep.jobs` (one job inside a worker),
:mod:`~workbench.sweep.executors` (local processes, Dask, serial),
:mod:`~workbench.sweep.results` (the record store, the table and figure) and
:mod:`~workbench.sweep.run` (:func:`run_sweep`). The command line is
:mod:`workbench.cli.sweep`.
"""

from __future__ import annotations

from workbench.sweep.jobs import captured_output, load_varied, run_job
from workbench.sweep.results import SweepResult
from workbench.sweep.run import run_sweep
from workbench.sweep.sweepfile import (
    EVALUATE_COLUMNS,
    EXECUTORS,
    JOB_KINDS,
    PARETO_COLUMNS,
    Axis,
    Job,
    Sweep,
    load_sweep,
)
from workbench.tomlfile import toml_dumps

__all__ = [
    "Axis",
    "Job",
    "Sweep",
    "SweepResult",
    "load_sweep",
    "run_sweep",
    "run_job",
    "load_varied",
    "captured_output",
    "toml_dumps",
    "EXECUTORS",
    "JOB_KINDS",
    "EVALUATE_COLUMNS",
    "PARETO_COLUMNS",
]
