"""The limit of performance (workbench.limit, issue 19): a 1-DOF seat, the three solver
routes, an independent re-simulation, and the command's bad input."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.actuators.ideal import IdealActuator
from workbench.body import BodyModel
from workbench.cli import main
from workbench.excitation import integrate
from workbench.limit import LinearLimit, RecordWindow, StudyLimit, element_model, least_travel
from workbench.metrics import tfe as metric_tfe
from workbench.plant import build_plant
from workbench.studies import load_design
from workbench.timing import LoopTiming

FS = 250.0  # Hz: the least rate Wd allows, short problems
TRANSIENT = 1.0  # s
F_MAX = 300.0  # N: holding the seat still takes at most ~230 N on this record
F_C = 10.0  # Hz
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def one_dof():
    """A 90 kg mass on 15 kN/m and 1 kN s/m, white-noise base acceleration (seeded), the
    ideal actuator with a 10 Hz bandwidth, the controller at FS with one sample's delay."""
    rng = np.random.default_rng(1)
    motion = integrate(rng.normal(0.0, 1.0, int(4 * FS)), FS, highpass_hz=0.5, order=2)
    plant = build_plant(BodyModel((90.0,), ()), 15000.0, 1000.0)
    el = IdealActuator({"f_c": F_C}, max_force=F_MAX)
    window = RecordWindow.of_record(
        motion.displacement, motion.velocity, motion.acceleration, FS, TRANSIENT, "Wd"
    )
    model = element_model(plant, el, el.parameter_vector())
    problem = LinearLimit(model, window, LoopTiming(FS, 1.0 / FS), (-F_MAX, F_MAX))
    return problem, plant


def test_loose_travel_holds_the_seat_nearly_still(one_dof):
    problem, _ = one_dof
    eps = float(np.abs(problem.window.qs).max())  # ε ≥ max |q_s|: the seat may stay put
    pt = problem.solve(eps)
    assert pt.status == "optimal" and pt.kind == "bound"
    assert pt.tfe <= 0.02
    assert np.abs(pt.commands).max() < F_MAX  # the force limit does not bind


def test_least_travel_makes_the_seat_follow_the_base(one_dof):
    problem, _ = one_dof
    least, status = least_travel(problem)
    assert status == "optimal" and least < 1e-4  # m: 300 N nearly pins the stroke
    pt = problem.solve(least * (1 + 1e-6))
    assert pt.status == "optimal"
    # Measured 0.978: the seat's sampled motion follows the base's, so its weighted
    # acceleration nearly does too; it can differ between the samples it is pinned at.
    # Not the issue's ≥ 0.98 for every actuator: with f_c 10 / 50 Hz and F_max 300, 1000,
    # 3000 N the least-travel optimum is 0.978/0.984, 0.979/0.983, 0.975/0.974, even where
    # the least travel is 1e-12 m (the deflection pinned to zero at every sample, the
    # sampled acceleration still free by what the motion between samples allows).
    assert 0.97 <= pt.tfe <= 1.02


def test_infeasible_epsilon_is_reported_not_raised(one_dof):
    problem, _ = one_dof
    least, _ = least_travel(problem)
    pt = problem.solve(least / 2)
    assert pt.status == "infeasible" and pt.tfe is None


def test_ipopt_transcriptions_and_cvxpy_agree(one_dof):
    problem, _ = one_dof
    eps = 1.5e-3  # m, below the open loop's 2.6 mm: the travel bound binds
    qp = problem.solve(eps, "cvxpy")
    col = problem.solve(eps, "collocation")
    ms = problem.solve(eps, "multiple_shooting")
    assert qp.status == col.status == ms.status == "optimal"
    assert 0.2 < qp.tfe < 0.9
    assert abs(col.tfe - qp.tfe) < 1e-6
    assert abs(ms.tfe - qp.tfe) < 1e-6
    assert abs(qp.travel - eps) < 1e-9  # the bound is active


def _resimulate(problem, plant, commands):
    """The optimal commands through the continuous ODE by scipy (DOP853), sample by sample,
    the base motion linear within a sample and the command held, one sample late."""
    w = problem.window.w
    n = problem.window.n
    held = np.concatenate([[0.0], commands])[np.clip(np.arange(n), 0, None)]  # u_{i-1}
    held[0] = 0.0
    omega = 2 * np.pi * F_C

    def rhs(t, s, i):
        wt = w[i] + (w[i + 1] - w[i]) * (t - i / FS) * FS
        x, force = s[:2], s[2]
        dx = plant.A @ x + plant.Bs @ wt + plant.Ba[:, 0] * (-force)
        return np.concatenate([dx, [omega * (held[i] - force)]])

    s = np.zeros(3)
    states = [s]
    for i in range(n - 1):
        sol = solve_ivp(rhs, (i / FS, (i + 1) / FS), s, "DOP853", args=(i,), rtol=1e-12, atol=1e-15)
        s = sol.y[:, -1]
        states.append(s)
    states = np.array(states)
    acc = states[:, :2] @ plant.C1[0] + w @ plant.D1s[0] - plant.D1a[0, 0] * states[:, 2]
    i0 = problem.window.first
    deflection = states[:, 0] - w[:, 0]
    return metric_tfe(acc, problem.window.base_acc, FS, weighting="Wd", transient=TRANSIENT), float(
        np.abs(deflection[i0:]).max()
    )


def test_optimum_resimulated_independently(one_dof):
    problem, plant = one_dof
    pt = problem.solve(1.5e-3)
    tfe, travel = _resimulate(problem, plant, pt.commands)
    assert tfe == pytest.approx(pt.tfe, rel=1e-7)
    assert travel == pytest.approx(pt.travel, abs=1e-10)


@pytest.fixture(scope="module")
def short_design(tmp_path_factory):
    """designs/seat_x_AT1x.toml on a 4 s record with a 1 s warm-up at 250 Hz."""
    text = (ROOT / "designs" / "seat_x_AT1x.toml").read_text()
    spectrum = (ROOT / "data" / "spectra" / "AT1x.csv").resolve()
    text = text.replace('"../data/spectra/AT1x.csv"', f'"{spectrum}"')
    text = re.sub(r"duration = 130\.0", "duration = 4.0", text)
    text = re.sub(r"transient = 10\.0", "transient = 1.0", text)
    text = re.sub(r"fs = 500\.0", "fs = 250.0", text)
    text = re.sub(r"rate = 500\.0", "rate = 250.0", text)
    text = re.sub(r"delay = 0\.002 ", "delay = 0.004 ", text)
    text = text.replace('"../data/actuators/', f'"{(ROOT / "data" / "actuators").resolve()}/')
    path = tmp_path_factory.mktemp("limit") / "short.toml"
    path.write_text(text)
    return str(path)


def test_json_front_has_exactly_the_keys(short_design, capsys):
    assert (
        main(
            [
                "-q",
                "limit",
                short_design,
                "--system",
                "ideal",
                "--points",
                "3",
                "--window",
                "4",
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"system", "window_s", "points"}
    assert doc["system"] == "ideal" and doc["window_s"] == pytest.approx(4.0)
    assert len(doc["points"]) == 3
    for p in doc["points"]:
        assert set(p) == {"point", "epsilon", "tfe", "travel", "status", "kind"}
        assert p["status"] == "optimal" and p["kind"] == "bound"
        assert p["travel"] <= p["epsilon"] * (1 + 1e-6) + 1e-12
    tfes = [p["tfe"] for p in doc["points"]]
    assert tfes == sorted(tfes, reverse=True)  # more travel, less TFE


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--system", "ideal", "--window", "10"], "--window 10 s"),
        (["--system", "passive"], "passive"),
        (["--system", "hover"], "hover"),
        (["--system", "ideal", "--points", "1"], "--points 1"),
        (["--system", "semi-active", "--kind", "estimate", "--starts", "0"], "--starts 0"),
        (["--system", "semi-active", "--iterations", "0"], "--iterations 0"),
        (["--system", "ideal", "--workers", "0"], "--workers 0"),
        (["--system", "ideal", "--window", "4", "--segment", "0"], "--segment 0.0 s"),
        (["--system", "ideal", "--segment", "1", "--solver", "collocation"], "cvxpy only"),
        (["--system", "semi-active", "--segment", "1", "--kind", "both"], "--kind both"),
        (["--system", "ideal", "--overlap", "2"], "--overlap is for --segment"),
    ],
)
def test_bad_input_exits_2_naming_it(short_design, capsys, args, named):
    assert main(["-q", "limit", short_design, *args]) == 2
    assert named in capsys.readouterr().err


def test_segmented_front_from_the_command_line_bounds_the_single_qp(short_design, capsys):
    """``limit --segment``: the whole 4 s window in 1.2 s segments, 2 workers; at each of
    its ε the point is optimal, holds ε, and is at most the single window QP's TFE (the
    segments' sum is a bound of it, docs/science.md §12). How close it comes is
    tests/test_limit_segments.py's; here, at the least travel (the deflection pinned to
    ~1e-12 m, where the free starts weigh most) it was 0.875 against 0.958."""
    argv = ["-q", "limit", short_design, "--system", "ideal", "--window", "4", "--points"]
    argv += ["3", "--segment", "1.2", "--overlap", "0.3", "--workers", "2", "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["window_s"] == pytest.approx(4.0) and len(doc["points"]) == 3
    single = StudyLimit(load_design(short_design), "ideal", 4.0)
    for p in doc["points"]:
        assert p["status"] == "optimal" and p["kind"] == "bound"
        assert p["travel"] <= p["epsilon"] * (1 + 1e-6) + 1e-12
        whole = single.solve(p["epsilon"])
        assert whole.status == "optimal"
        assert p["tfe"] <= whole.tfe * (1 + 1e-6) + 1e-9
