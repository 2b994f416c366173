"""LQ on equal terms (issue 16, item 7): the delay-augmented discrete LQ and the LQG.

The delay-augmented gain is checked against ``control.dlqr`` on matrices built here
independently (the zero-order hold by one matrix exponential, the one-sample delay as
one buffer state); the sampled plant's free response against the continuous plant's.
"""

from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg

from workbench.lq import lq_curve
from workbench.lq_sampled import delayed_plant, discrete_lq_gain, kalman_gain, simulate
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def plant():
    d = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    return lq_curve(d.augmented_plant(d.shaping_filter()), d.name, weights=[100.0]).plant


def test_the_delay_augmented_gain_is_dlqr_on_the_same_matrices(plant):
    T, rho, r = 0.002, 100.0, 1e-8
    dp = delayed_plant(plant, T, T)  # one controller sample of dead time
    a, bu = plant.A, plant.B_u
    n = a.shape[0]
    blk = np.zeros((n + 1, n + 1))
    blk[:n, :n], blk[:n, n:] = a * T, bu * T
    E = scipy.linalg.expm(blk)
    phi, gam = E[:n, :n], E[:n, n:]
    # [x_{j+1}; u_j] = [[Φ, Γ], [0, 0]] [x_j; u_{j-1}] + [0; 1] u_j
    A = np.block([[phi, gam], [np.zeros((1, n)), np.zeros((1, 1))]])
    B = np.vstack([np.zeros((n, 1)), [[1.0]]])
    keep = np.array([i for i in range(n + 1) if i not in set(plant.blocks["wd_base"])])
    cz = np.vstack([plant.output("aw_seat"), plant.output("travel")])
    cz = np.hstack([cz, np.zeros((2, 1))])[:, keep]
    K, _, _ = control.dlqr(
        A[np.ix_(keep, keep)], B[keep], cz.T @ np.diag([1.0, rho]) @ cz, np.array([[r]])
    )
    ours = discrete_lq_gain(dp, rho, r)
    assert ours[keep] == pytest.approx(np.asarray(K).ravel(), rel=1e-7, abs=1e-9)
    assert np.all(ours[list(plant.blocks["wd_base"])] == 0)


def test_the_sampled_plant_holds_the_continuous_free_response(plant):
    """Without a command, ζ_{j+1} = A ζ_j is the continuous plant's e^{A T} exactly."""
    T = 0.002
    dp = delayed_plant(plant, T, 0.003)  # 1.5 samples: a late and an early part
    n = plant.A.shape[0]
    assert dp.A.shape == (n + 2, n + 2)
    assert dp.A[:n, :n] == pytest.approx(scipy.linalg.expm(plant.A * T), rel=1e-9, abs=1e-12)
    # a command held from before the dead time reaches the plant as the continuous hold does
    ge = dp.A[:n, n : n + 2].sum(axis=1)
    blk = np.zeros((n + 1, n + 1))
    blk[:n, :n], blk[:n, n:] = plant.A * T, plant.B_u * T
    assert ge == pytest.approx(scipy.linalg.expm(blk)[:n, n], rel=1e-8, abs=1e-14)


def test_lqg_with_the_loops_sensors_costs_more_than_full_information(plant):
    """The estimate can only lose information: at the same gain the LQG's mean square
    cost over one long seeded run is no lower than the full-information one's."""
    T, rho = 0.002, 100.0
    dp = delayed_plant(plant, T, T)
    K = discrete_lq_gain(dp, rho, 1e-8)
    L = kalman_gain(dp, (5e-6, 0.005))
    full = simulate(dp, K, 30000, 3, 2000.0)
    lqg = simulate(dp, K, 30000, 3, 2000.0, kalman=L, noise=(5e-6, 0.005))

    def cost(res):
        return res["tfe"] ** 2 + rho * res["travel_rms"] ** 2 / 0.26**2

    assert cost(lqg) >= cost(full) * 0.99
    assert lqg["clipped"] == 0 and full["clipped"] == 0


def test_without_sensor_noise_there_is_no_lqg_and_the_report_says_only_what_exists():
    """A design whose [loop] sensors have no noise gets the discrete LQ only (a Kalman
    filter of noise-free measurements is no estimate), and the report's table has its
    column alone."""
    from dataclasses import replace
    from types import SimpleNamespace

    from workbench.compare import sampled_lq_baselines
    from workbench.lq_sampled import LABELS
    from workbench.report import lq_sampled_section
    from workbench.sensors import SensorSpec

    d = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    quiet = replace(d.loop, deflection=SensorSpec(), accelerometer=SensorSpec())
    d = replace(d, loop=quiet)
    curves = sampled_lq_baselines(d, weights=[100.0], duration=10.0)
    assert set(curves) == {"dlq"} and len(curves["dlq"]) == 1
    text = lq_sampled_section(SimpleNamespace(lq_sampled=curves | {"lqg": []}), d)
    assert LABELS["dlq"] in text and LABELS["lqg"] not in text
