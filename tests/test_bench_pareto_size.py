"""The arithmetic of benchmarks/bench_pareto_size.py, against hand-made examples.

Its time-to-criterion decides the issue-18 ratios, its reference front what they are
measured against, and its variant text which decision variables each size has; all
three are checked here without running the benchmark.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench(load_script):
    return load_script("benchmarks/bench_pareto_size.py")


def test_the_reference_front_is_placed_as_the_workbench_places_its_points(bench):
    """τ_1 the least travel, τ_N the travel of the least TFE, evenly between; at each the
    least TFE at no more travel (0.1 % slack), worked out by hand."""
    travel = np.array([1.0, 1.0005, 2.0, 4.0, 2.5, 6.0])
    tfe = np.array([0.95, 0.90, 0.60, 0.30, 0.62, 0.35])
    taus, ref = bench.reference_front(travel, tfe, 4)
    assert taus.tolist() == [1.0, 2.0, 3.0, 4.0]  # the least TFE (0.30) is at 4.0, not 6.0
    # τ = 1: 1.0005 <= 1.001 counts (0.90); τ = 3: 2.0 and 2.5 (0.60); τ = 4: 0.30
    assert ref.tolist() == [0.90, 0.60, 0.60, 0.30]


def test_the_time_to_criterion_is_the_latest_first_match(bench):
    """Three reference points matched at 2, 5 and 3 s: the criterion is met at 5 s with
    the evaluations made by then; a tighter tolerance is met later or never."""
    taus, ref = np.array([1.0, 2.0, 3.0]), np.array([1.0, 0.5, 0.2])
    t = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    travel = np.array([0.9, 1.0, 2.9, 2.5, 2.0, 3.0])
    tfe = np.array([1.2, 1.03, 0.203, 0.52, 0.504, 0.2])
    sec, n, excess = bench.time_to_criterion(t, travel, tfe, taus, ref, 0.05)
    assert (sec, n) == (5.0, 5)  # point 1 at 2 s (1.03), 3 at 3 s (0.203), 2 at 5 s (0.504)
    assert excess == pytest.approx(0.03)  # the worst at the end: point 1, 1.03 / 1.0
    sec1, n1, _ = bench.time_to_criterion(t, travel, tfe, taus, ref, 0.01)
    assert (sec1, n1) == (None, None)  # point 1 never within 1 %
    none = bench.time_to_criterion(t, travel + 10.0, tfe, taus, ref, 0.05)
    assert none[0] is None and math.isinf(none[2])  # no evaluation at no more travel


@pytest.mark.parametrize(
    ("size", "names"),
    [
        (2, ("k1", "k2")),
        (4, ("k_deflection", "k_seat_velocity", "f_seat_velocity", "zeta_seat_velocity")),
        (
            8,
            (
                "k_deflection",
                "k_seat_velocity",
                "k_c1",
                "f_seat_velocity",
                "zeta_seat_velocity",
                "f_c1",
                "cs",
                "ds",
            ),
        ),
    ],
)
def test_each_size_varies_its_named_variables(bench, tmp_path, size, names):
    """The variant's decision variables as the workbench reads them (no NLP built)."""
    text = (REPO / "designs" / "seat_x_AT1x.toml").read_text()
    path = tmp_path / "v.toml"
    path.write_text(bench.variant_text(text, "active", size, 12.0, 2.0))
    design = load_design(path)
    settings = design.system("active").settings
    assert design.excitation.duration == 12.0 and design.excitation.transient == 2.0
    structure = design.system("active").controller
    params = structure.parameter_names if not structure.is_default else ("k1", "k2")
    assert tuple(params) + tuple(n for n, _, _ in settings.design_bounds) == names
    with pytest.raises(ValueError, match="--size 3"):
        bench.variant_text(text, "active", 3, 12.0, 2.0)
