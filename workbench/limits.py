"""The limits a design must keep, checked when it is loaded (before any work).

A value the workbench accepts must be one it can finish with: past these limits a design
is refused with the limit and the key named (exit code 2), never left to build or run
for minutes, run out of memory, or overflow.

- ``MAX_SUBSTEPS`` = 1000: RK4 substeps per sample (the loop's fastest rate × the
  sample period × 2);
- ``MAX_SAMPLES`` = 2 000 000: samples of a record (synthesised: duration × fs;
  measured: its rows);
- ``BYTES_PER_SAMPLE`` = 1000: memory a sample takes at the peak of a front (about
  840 B measured);
- ``MAX_ACCELERATION_RMS`` = 1000 m/s²: a record's or spectrum's rms (about 100 g);
- ``EXCITATION_FLOOR`` = 1e-4 m/s²: the least rms of a record about its mean, and the
  least weighted a_w of the base (ISO 2631-1's perception threshold is about 0.015);
- ``MAX_GAIN`` = 1e9: |k1| in N/m and |k2| in N s/m of a gain pair asked for;
- ``MAX_OCCUPANT_MASS`` = 1000 kg: a preset's occupant mass.

The memory estimate of a record is ``samples × BYTES_PER_SAMPLE`` (2 GB at the sample
limit): the front's NLP holds the simulation with its sensitivities, a few hundred
doubles per sample, beside the compiled simulator (a 10⁷-sample record ran out of memory
at 8.4 GB).
"""

from __future__ import annotations

__all__ = [
    "MAX_SUBSTEPS",
    "MAX_SAMPLES",
    "BYTES_PER_SAMPLE",
    "MAX_ACCELERATION_RMS",
    "EXCITATION_FLOOR",
    "MAX_GAIN",
    "MAX_OCCUPANT_MASS",
    "memory_estimate",
]

MAX_SUBSTEPS = 1000
MAX_SAMPLES = 2_000_000
BYTES_PER_SAMPLE = 1000
MAX_ACCELERATION_RMS = 1000.0  # m/s²
EXCITATION_FLOOR = 1e-4  # m/s²
MAX_GAIN = 1e9  # N/m and N s/m
MAX_OCCUPANT_MASS = 1000.0  # kg


def memory_estimate(samples: float) -> float:
    """Estimated peak memory of a front on a record of ``samples`` samples, bytes.

    Parameters
    ----------
    samples
        Samples of the record (count).
    """
    return float(samples) * BYTES_PER_SAMPLE
