"""Raw lab signals → named SI signals for record-based identification (issue 7, part 2).

Lab records rarely come as the tidy ``t x v F`` tables of the plain path: files are CSV
(any delimiter, with or without a header) or MATLAB MAT files with their own names, units
and sampling rates, the velocity is often not logged, and start-up transients must go.
This module reads one record file as a study's ``[signals]`` table declares it and
returns the signals in SI on one uniform time grid. Processing order, the same for every
record of a study (fit and validation alike):

1. **Read** (:func:`read_table` for CSV/TXT, :func:`read_mat` for MAT v4–v7.2) and map
   the file's columns or variables to the quantities ``t`` (time), ``x`` (stroke),
   ``v`` (stroke velocity), ``F`` (force) and ``u`` (the command input as it varies).
   Only the mapped columns of a table are read as numbers; a MAT file's 2-D variable
   gives a channel per column ``name[:, j]`` or row ``name[j, :]`` (:func:`mat_selection`).
2. **Units** to SI by the tables in :data:`UNITS` (an unknown unit is refused).
3. **Time**: the time column if it is uniform; rebuilt as ``t0 + k/sample_rate`` when
   there is no time column or its printed values repeat (printed too coarsely) or step
   unevenly; a declared rate must agree with an intact time column within 1 %.
4. **Rates**: every signal's rate (time column, ``sample_rate`` or ``sample_rates``);
   signals of one record must last equally long (within 1.5 samples of the slower one),
   and different rates need a declared ``resample`` rate. Resampling by
   :func:`resample` (polyphase FIR, zero phase); the input ``u`` by linear
   interpolation (no ringing of on/off commands beyond their range).
5. **Velocity** from the stroke when asked (:func:`derive_velocity`: a zero-phase
   Butterworth low-pass then central differences, a Savitzky–Golay derivative, or plain
   central differences), over the whole record before trimming, so filter edge
   effects fall into what trimming removes.
6. **Trim** ``[start_s, end_s]`` (seconds from the first sample), then **split** into a
   fit part and a validation part (:func:`split_signals`).

Every step is written to :attr:`RecordSignals.info`, which the identification report
shows. No science happens here beyond signal conditioning; the models and the fit live
in :mod:`workbench.identify.records`.

The package's modules: :mod:`~workbench.identify.signals.spec` (the ``[signals]``
table, units), :mod:`~workbench.identify.signals.tables` (reading CSV/TXT and MAT files)
and :mod:`~workbench.identify.signals.conditioning` (steps 2–6).
"""

from workbench.identify.signals.conditioning import (
    RecordSignals,
    derive_velocity,
    read_signals,
    resample,
    split_signals,
)
from workbench.identify.signals.spec import (
    INPUT_UNITS,
    QUANTITIES,
    UNITS,
    MatSelection,
    SignalSpec,
    VelocityFilter,
    input_unit_factor,
    mat_selection,
    parse_signal_spec,
    unit_factor,
)
from workbench.identify.signals.tables import Table, read_mat, read_table

__all__ = [
    "INPUT_UNITS",
    "QUANTITIES",
    "UNITS",
    "MatSelection",
    "RecordSignals",
    "SignalSpec",
    "Table",
    "VelocityFilter",
    "derive_velocity",
    "input_unit_factor",
    "mat_selection",
    "parse_signal_spec",
    "read_mat",
    "read_signals",
    "read_table",
    "resample",
    "split_signals",
    "unit_factor",
]
