"""Make the *generated* (synthetic, not measured) apparent-mass curve of the example.

No measured apparent-mass data is shipped or shared with this project. This script
makes a stand-in for the example study ``identification/body_x_apparent_mass.toml``:
the fore-aft (x) apparent mass of the body preset ``seated_x_3dof`` (90 kg occupant,
the project's own illustrative parameters, docs/science.md §1) on a rigid seat, with

- the seat (mass 1) moving with the base; the force is that of the links from the seat
  to the occupant (``interface = "seat"``), the seat frame's own mass not included;
- the hands' link to the steering wheel (c2, d2) moving with the platform
  (``anchors = "cab"``), as on a test rig;
- 76 frequencies 0.25–19.0 Hz, twelve an octave (f_k = 0.25 · 2^(k/12) Hz);
- seeded 3 % relative noise: H_meas = H · exp(0.03 (ε₁ + j ε₂)), ε₁, ε₂ independent
  standard normal (seed 2631): 3 % on the magnitude (log-normal) and 0.03 rad (1.7°)
  on the phase.

The response is computed here with NumPy from the body's matrices (eqs 3.2–3.6) by a
complex solve of (C − ω² M + jω D) q = f with q_1 = 1 imposed, independently of the
CasADi model the fit uses. Run from the repository root:
``python data/apparent_mass/make_generated.py``; it rewrites
``seated_x_3dof_generated.csv`` beside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.body import BodyModel, seated_x_3dof

HERE = Path(__file__).resolve().parent
OUT = HERE / "seated_x_3dof_generated.csv"
SEED = 2631
NOISE = 0.03  # relative (3 %)
FREQUENCIES = 0.25 * 2.0 ** (np.arange(76) / 12.0)  # Hz, 1/12 octave, 0.25–19.0 Hz


def apparent_mass_numpy(body: BodyModel, f_hz: np.ndarray) -> np.ndarray:
    """Apparent mass F/a_s (kg, complex) on a rigid seat, cab anchors, seat interface."""
    m, d, c = body.matrices(0.0, 0.0)  # no suspension: mass 1 is held to the base
    c_anchor, d_anchor = body.anchor_vectors()
    out = np.empty(f_hz.size, dtype=complex)
    for k, f in enumerate(f_hz):
        w = 2 * np.pi * f
        z = c + 1j * w * d - w**2 * m  # dynamic stiffness
        # occupant rows with q_1 = 1; the anchors move with the platform (cab)
        rhs = -z[1:, 0] + c_anchor[1:] + 1j * w * d_anchor[1:]
        q = np.linalg.solve(z[1:, 1:], rhs)
        # the seat's force on the occupant: row 1 of the links' dynamic stiffness
        links = z[0].copy()
        links[0] += w**2 * m[0, 0]
        out[k] = (links[0] + links[1:] @ q) / (-(w**2))
    return out


def main() -> None:
    body = seated_x_3dof(90.0)
    h = apparent_mass_numpy(body, FREQUENCIES)
    rng = np.random.default_rng(SEED)
    eps = rng.standard_normal((2, FREQUENCIES.size))
    h_meas = h * np.exp(NOISE * (eps[0] + 1j * eps[1]))
    lines = [
        "# GENERATED, NOT MEASURED: apparent mass of the body preset seated_x_3dof (90 kg)",
        "# on a rigid seat (x axis, anchors cab, interface seat) with seeded 3 % noise;",
        "# made by data/apparent_mass/make_generated.py (seed 2631). See README.md.",
        "frequency_hz,apparent_mass_kg,phase_deg",
    ]
    for f, v in zip(FREQUENCIES, h_meas, strict=True):
        lines.append(f"{f:.6g},{abs(v):.6g},{np.degrees(np.angle(v)):.5f}")
    OUT.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT} ({FREQUENCIES.size} points)")


if __name__ == "__main__":
    main()
