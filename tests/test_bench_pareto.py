"""The arithmetic of benchmarks/bench_pareto.py, against independent calculations.

Its hypervolumes decide the issue's speed criterion and its floor backs the report of
that criterion, so both are checked here without running the benchmark itself.
"""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(load_script):
    return load_script("benchmarks/bench_pareto.py")


def _union_area(points: np.ndarray, ref=(1.0, 1.0), n: int = 2000) -> float:
    """Area dominated inside the box, by counting the cells of an n × n raster."""
    c = (np.arange(n) + 0.5) / n
    x1, x2 = np.meshgrid(c * ref[0], c * ref[1], indexing="ij")
    covered = np.zeros_like(x1, dtype=bool)
    for f1, f2 in points:
        covered |= (x1 >= f1) & (x2 >= f2)
    return covered.mean() * ref[0] * ref[1]


def test_hypervolume_is_the_dominated_area(bench):
    """Against a raster count of the dominated region (grid 2000², error below 1e-3),
    with a dominated point, a point outside the box and a non-finite one ignored."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.05, 0.95, (12, 2))
    extra = np.array([[0.99, 0.99], [1.2, 0.1], [np.nan, 0.2]])
    hv = bench.hypervolume_2d(np.vstack([pts, extra]))
    assert hv == pytest.approx(_union_area(pts), abs=1e-3)
    # two rectangles overlapping in one: 0.8·0.5 + 0.5·0.8 − 0.5·0.5
    assert bench.hypervolume_2d(np.array([[0.2, 0.5], [0.5, 0.2]])) == pytest.approx(0.55)


def test_best_subset_hypervolume_is_the_best_of_all_subsets(bench):
    """The dynamic programme against every subset of at most k points (brute force)."""
    rng = np.random.default_rng(4)
    pts = rng.uniform(0.0, 0.9, (9, 2))
    for k in (1, 2, 3, 5):
        brute = max(
            bench.hypervolume_2d(pts[list(c)])
            for j in range(1, k + 1)
            for c in itertools.combinations(range(len(pts)), j)
        )
        assert bench.best_subset_hypervolume(pts, k) == pytest.approx(brute, abs=1e-12)


def test_the_floor_adds_what_its_docstring_says(bench, capsys):
    """setup + n (m·t_sens + t_exact), and + n·seeds·t_exact with the fresh seeds; the
    goal's allowance is NSGA-II's time over the speed goal (values of the 14:53 run)."""
    wb = {
        "setup_seconds": 3.034,
        "sensitivity_simulations": 1192,
        "unit_seconds": {
            "sensitivity": 0.0775,
            "exact": 0.1060,
            "seeds": 3,
            "points": 10,
            "fewest_iterations": 41,
        },
    }
    bench._floor(wb, 25.56)
    out = capsys.readouterr().out
    bare = 3.034 + 10 * (0.0775 + 0.1060)
    seeded = bare + 10 * 3 * 0.1060
    fewest = 3.034 + 10 * (41 * 0.0775 + 0.1060)
    assert f"allows {25.56 / bench.SPEED_GOAL:.1f} s" in out
    assert re.search(rf"1 NLP simulation per point\s+{bare:.1f} s \({seeded:.1f} s\)", out)
    assert re.search(
        rf"41 Ipopt iterations\s+{fewest:.1f} s \({fewest + seeded - bare:.1f} s\)", out
    )
    assert "119 NLP simulations per point" in out
