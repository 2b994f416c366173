"""Input vibration of the seat base: target spectra, synthesis, integration, records.

What this module is for: the base excitation of paper §3 (Fig. 7) and docs/science.md §2.
A one-sided acceleration power spectral density (PSD) is given as a table or a
parametric shape; a seeded random record with that PSD (and a target rms) is
synthesised; it is integrated twice, drift-free, to base velocity and displacement;
and the generated PSD is compared with the target in one-third-octave bands (Fig. 7).
Measured acceleration records (CSV) can be loaded instead of a synthesised one.

- :class:`Spectrum`: a one-sided acceleration PSD S(f) in (m/s²)²/Hz, from a table
  (:meth:`Spectrum.from_table`, :func:`load_spectrum_csv`; log-log interpolation,
  zero outside the table), a shape (:meth:`Spectrum.gaussian`, :meth:`Spectrum.band`),
  a weighted :meth:`Spectrum.sum` of spectra, or a study-file table
  (:meth:`Spectrum.from_spec`).
- :func:`synthesize`: random-phase sum of sinusoids on the FFT grid.
- :func:`highpass_state_space`, :func:`integrate`: the drift-removal high-pass applied
  consistently to acceleration, velocity and displacement, giving a
  :class:`BaseMotion`.
- :func:`load_acceleration_csv`: a measured record in m/s² with its sample rate.
- :func:`third_octave_bands`, :func:`band_edges`, :func:`band_power`,
  :func:`psd_comparison`: one-third-octave bands of IEC 61260-1 (base 10) and the
  band comparison of target and generated PSD, a :class:`PsdComparison`.

The methods are described where they are implemented: the synthesis in
:mod:`workbench.excitation.synthesis`, the drift-free integration in
:mod:`workbench.excitation.integration`, the one-third-octave bands in
:mod:`workbench.excitation.bands`; spectra are in :mod:`workbench.excitation.spectrum`
and measured records in :mod:`workbench.excitation.records`.
"""

from workbench.excitation.bands import (
    PsdComparison,
    band_edges,
    band_power,
    psd_comparison,
    third_octave_bands,
)
from workbench.excitation.integration import BaseMotion, highpass_state_space, integrate
from workbench.excitation.records import (
    ACCELERATION_UNITS,
    STANDARD_GRAVITY,
    load_acceleration_csv,
)
from workbench.excitation.spectrum import Spectrum, load_spectrum_csv
from workbench.excitation.synthesis import synthesize

__all__ = [
    "STANDARD_GRAVITY",
    "ACCELERATION_UNITS",
    "Spectrum",
    "load_spectrum_csv",
    "synthesize",
    "BaseMotion",
    "highpass_state_space",
    "integrate",
    "load_acceleration_csv",
    "third_octave_bands",
    "band_edges",
    "band_power",
    "PsdComparison",
    "psd_comparison",
]
