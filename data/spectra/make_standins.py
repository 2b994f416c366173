"""Make the stand-in input spectra AT1x, AT2x, RV1x and the vertical example's spectrum.

The paper's measured inputs (AT1x, AT2x: tractor on road at 30 / 40 km/h; RV1x: rail
vehicle) are not public. These are the workbench's own *stand-ins* under the same
names (docs/science.md §2): smooth one-sided acceleration PSDs, (m/s²)²/Hz,

- AT1x: 85 % of the power in a Gaussian peak at 1.5 Hz, 15 % in a Gaussian at 3.5 Hz
  (σ 0.8 Hz) — tractor-like, energy mainly 0.5–5 Hz;
- AT2x: 85 % in a Gaussian peak at 1.8 Hz, 15 % in a Gaussian at 4.5 Hz (σ 1.0 Hz);
- RV1x: a broad band 1–12 Hz (second-order skirts) plus a Gaussian lateral car-body
  peak at 1.4 Hz (σ 0.3 Hz) — rail-like, weak below 1 Hz.

How they were made: the width of each main peak (AT1x, AT2x) and the weight of the
peak (RV1x) were solved (Brent's method) so that the passive seat of the shipped
designs (body preset ``seated_x_3dof`` at 90 kg, c_s = 15 kN/m, d_s = 1 kN s/m, inertial
anchors, 0.2 Hz second-order drift-removal high-pass) has the paper's passive TFE
(Table 1: 1.104, 1.132, 1.107) in the frequency domain; for a linear passive seat TFE
does not depend on the level. The level (rms) was then solved so that the time-domain
simulation of the shipped design, with its default seed and duration, has the
paper's passive maximum travel (5.3, 6.9, 0.2 mm).

The vertical example's spectrum ``ISO8608_A_3mps.csv`` is the ISO 8608:2016 road
profile of class A (G_d(n0) = 16e-6 m³ at n0 = 0.1 cycle/m, waviness w = 2) at 3 m/s,
turned into an acceleration PSD, G_a(f) = (2π)^4 G_d(n0) n0² V f², band-limited to
0.5–20 Hz, taken as the seat-base motion of a machine without a primary suspension
(a strong simplification, for the example only).

Run from the repository root: ``python data/spectra/make_standins.py``. It rewrites
the CSV files of this folder.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from workbench.body import seated_x_3dof
from workbench.plant import build_plant
from workbench.studies import load_design
from workbench.weighting import weighting_response

HERE = Path(__file__).resolve().parent
F = np.geomspace(0.05, 50.0, 400)  # Hz, the table's grid
TFE_TARGET = {"AT1x": 1.104, "AT2x": 1.132, "RV1x": 1.107}  # paper Table 1, passive
TRAVEL_TARGET = {"AT1x": 5.3e-3, "AT2x": 6.9e-3, "RV1x": 0.2e-3}  # m, paper Table 1


def gaussian(f: np.ndarray, f0: float, sigma: float) -> np.ndarray:
    """Gaussian of unit area in f (1/Hz)."""
    g = np.exp(-0.5 * ((f - f0) / sigma) ** 2)
    return g / np.trapezoid(g, f)


def band(f: np.ndarray, f_low: float, f_high: float, order: int = 2) -> np.ndarray:
    """Band with Butterworth-like skirts of the given order, unit area (1/Hz)."""
    b = 1.0 / (1.0 + (f_low / f) ** (2 * order)) / (1.0 + (f / f_high) ** (2 * order))
    return b / np.trapezoid(b, f)


SHAPES = {
    "AT1x": lambda f, q: 0.85 * gaussian(f, 1.5, q) + 0.15 * gaussian(f, 3.5, 0.8),
    "AT2x": lambda f, q: 0.85 * gaussian(f, 1.8, q) + 0.15 * gaussian(f, 4.5, 1.0),
    "RV1x": lambda f, q: (1.0 - q) * band(f, 1.0, 12.0) + q * gaussian(f, 1.4, 0.3),
}
BRACKETS = {"AT1x": (0.2, 1.5), "AT2x": (0.1, 1.5), "RV1x": (0.0, 1.0)}


def stationary_tfe(shape: np.ndarray, f: np.ndarray) -> float:
    """Passive TFE of the shipped seat for an input PSD shape, in the frequency domain."""
    plant = build_plant(seated_x_3dof(), 15e3, 1e3)
    s = 2j * np.pi * f
    wc = 2 * np.pi * 0.2
    hp = s**2 / (s**2 + np.sqrt(2) * wc * s + wc**2)
    ha = np.empty(f.size, dtype=complex)
    eye = np.eye(plant.nx)
    for i, si in enumerate(s):
        g = plant.C1[0] @ np.linalg.solve(si * eye - plant.A, plant.Bs) + plant.D1s[0]
        ha[i] = g[0] / si**2 + g[1] / si  # base acceleration -> seat acceleration
    w2 = np.abs(weighting_response("Wd", f)) ** 2
    sp = shape * np.abs(hp) ** 2
    return float(np.sqrt(np.trapezoid(w2 * np.abs(ha) ** 2 * sp, f) / np.trapezoid(w2 * sp, f)))


def solve_shape(name: str) -> tuple[float, np.ndarray]:
    """The shape parameter that gives the target TFE, and the unit-power shape on F."""
    fine = np.geomspace(0.02, 60.0, 6000)
    q = brentq(
        lambda q: stationary_tfe(SHAPES[name](fine, q), fine) - TFE_TARGET[name],
        *BRACKETS[name],
        xtol=1e-6,
    )
    shape = SHAPES[name](F, q)
    return q, shape / np.trapezoid(shape, F)


def solve_level(name: str) -> float:
    """The rms (m/s²) at which the shipped design's passive max travel is the target."""
    design = load_design(HERE.parents[1] / "designs" / f"seat_x_{name}.toml")
    rms0 = design.excitation.rms
    travel = design.simulate("passive").summary("max")["travel_max"]
    return rms0 * TRAVEL_TARGET[name] / travel  # linear seat away from the end stops


def write_table(path: Path, f: np.ndarray, psd: np.ndarray, header: str) -> None:
    """Write a spectrum table with columns f_hz, psd_m2s4_per_hz."""
    rows = "\n".join(f"{fi:.6g},{pi:.6g}" for fi, pi in zip(f, psd, strict=True))
    del header  # provenance is in README.md beside the tables
    path.write_text(f"f_hz,psd_m2s4_per_hz\n{rows}\n")


def main() -> int:
    """Rewrite the spectrum tables (shapes first, then levels from the designs)."""
    for name in SHAPES:
        q, shape = solve_shape(name)
        path = HERE / f"{name}.csv"
        write_table(path, F, shape, f"stand-in {name}, unit power; shape parameter {q:.6g}")
        print(f"{name}: shape parameter {q:.6g}, TFE {stationary_tfe(shape, F):.4f}")
    f_iso = np.geomspace(0.5, 20.0, 120)
    iso = (2 * np.pi) ** 4 * 16e-6 * 0.1**2 * 3.0 * f_iso**2  # (2π)^4 G_d(n0) n0² V f²
    write_table(
        HERE / "ISO8608_A_3mps.csv",
        f_iso,
        iso,
        "ISO 8608 class A road at 3 m/s as base acceleration PSD, 0.5-20 Hz",
    )
    print("levels (rms, m/s^2) for the designs' [excitation] rms:")
    for name in SHAPES:
        print(f"  {name}: {solve_level(name):.5g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
