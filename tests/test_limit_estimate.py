"""The estimate of the limit (workbench.limit.estimate, issue 19 item 2(b)): the MR damper's
own fitted Bouc–Wen model with the coil current as the decision, on a short window of
AT1x's semi-active seat: an independent NumPy RK4 re-simulation of its current sequence,
the bound below it, an infeasible ε reported."""

import json
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from workbench.cli import main
from workbench.limit import LinearLimit, RecordWindow, force_model
from workbench.limit.estimate import ElementEstimate
from workbench.limit.study import RELAXED_SPEED_FACTOR
from workbench.studies import load_design
from workbench.timing import LoopTiming

ROOT = Path(__file__).resolve().parents[1]
LENGTH, WARMUP = 0.6, 0.2  # s: a short window with a short warm-up (the design's is 10 s)
EPS = 0.0015  # m: binds on this window (the passive seat travels ~2 mm here)


@pytest.fixture(scope="module")
def seat():
    """AT1x's semi-active seat (the fitted UTFSM damper, 0–1 A) on its record's first
    0.6 s, the bound (the relaxed force box) and the estimate on the same window."""
    d = load_design(ROOT / "designs" / "seat_x_AT1x.toml")
    m, e = d.base_motion(), d.excitation
    win = RecordWindow.of_record(
        m.displacement, m.velocity, m.acceleration, e.fs, WARMUP, d.weighting, LENGTH
    )
    loop = d.closed_loop("semi-active")
    plant, el = loop.plant, d.system("semi-active").element
    p = el.parameter_vector()
    stroke = d.suspension.travel_limit
    speed = RELAXED_SPEED_FACTOR * float(np.abs(win.qs_dot).max())

    def bound(eps):
        box = el.force_box(min(eps, stroke), speed, p)
        qp = LinearLimit(force_model(plant), win, LoopTiming(e.fs, 0.0), box, stroke)
        return qp.solve(eps)

    est = ElementEstimate(
        plant, el, p, win, d.timing, loop.substeps, loop.rest_command(), stroke,
        "semi-active", starts=2, seed=0, iterations=50, bound=bound,
    )  # fmt: skip
    return est, bound, plant, el, p, d


def _numpy_force(est, plant, el, p, commands, fs):
    """Element force per sample by a NumPy RK4 (one step a sample, base linear within it,
    the current held one sample late) through the damper's own force and dynamics."""
    pd = ca.DM(p)
    s, u, x, v = ca.SX.sym("s", 2), ca.SX.sym("u"), ca.SX.sym("x"), ca.SX.sym("v")
    law = ca.Function("law", [s, u, x, v], [el.force(s, u, x, v, pd), el.dynamics(s, u, x, v, pd)])
    w = est.window.w
    n, nx, h = w.shape[0], plant.nx, 1.0 / fs
    cur = np.concatenate([[0.0], np.asarray(commands).ravel()])  # [0] at rest, then u_0, …

    def rhs(z, wb, i):
        F, ds = (np.asarray(o, float).ravel() for o in law(z[nx:], i, z[0] - wb[0], z[1] - wb[1]))
        dx = plant.A @ z[:nx] + plant.Bs @ wb + plant.Ba[:, 0] * (-F[0])
        return np.concatenate([dx, ds]), F[0]

    z = np.asarray(est.simulate(commands).xc[0], float)  # the rest state
    force = np.zeros(n)
    for k in range(n):
        i = cur[k]  # the command of sample k−1 acts on sample k (delay one sample)
        _, force[k] = rhs(z, w[k], i)
        if k == n - 1:
            break
        w0, w1 = w[k], w[k + 1]
        k1, _ = rhs(z, w0, i)
        k2, _ = rhs(z + h / 2 * k1, (w0 + w1) / 2, i)
        k3, _ = rhs(z + h / 2 * k2, (w0 + w1) / 2, i)
        k4, _ = rhs(z + h * k3, w1, i)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return force


@pytest.fixture(scope="module")
def solved(seat):
    est = seat[0]
    return est.solve(EPS)


def test_estimate_force_resimulated_through_the_damper_model(seat, solved):
    est, _, plant, el, p, d = seat
    assert solved.status == "optimal" and solved.kind == "estimate"
    assert d.timing.plant_delay == (1, 0.0) and est.substeps == 1  # as _numpy_force assumes
    cmds = solved.commands
    assert cmds.min() >= 0.0 and cmds.max() <= el.current_max  # the current within 0–1 A
    ref = _numpy_force(est, plant, el, p, cmds, d.excitation.fs)
    sim = est.simulate(cmds)
    scale = float(np.abs(ref).max())
    assert scale > 1.0  # N: the damper acts
    assert np.abs(sim.force - ref).max() <= 1e-9 * scale
    # the NLP's own constraints vanish on that trajectory: the same model, the same
    # discretisation (after 50 iterations its last iterate misses them by Ipopt's
    # constraint violation: its force by 4e-4 of the peak, measured; 1000 iterations
    # close it to 1e-9, the next test)
    assert est.residual(cmds) <= 1e-9
    assert np.abs(est.solution.force - ref).max() <= 4e-3 * scale
    assert sim.travel <= EPS * (1 + 1e-9) and solved.travel == pytest.approx(sim.travel)


def test_the_nlps_own_force_equals_its_resimulation_once_ipopt_has_run_on(seat):
    """With 1000 L-BFGS iterations (one start) the NLP's own last iterate is a trajectory of
    the damper's model: its force equals the independent NumPy re-simulation of its own
    current sequence to 1e-9 (measured 5e-10; Ipopt still stops at its iteration limit,
    the kink keeping its stationarity test from closing)."""
    est0, bound, plant, el, p, d = seat
    est = ElementEstimate(
        plant, el, p, est0.window, d.timing, est0.substeps, est0.rest, est0.free_stroke,
        "semi-active", starts=1, seed=0, iterations=1000, bound=bound,
    )  # fmt: skip
    pt = est.solve(EPS)
    assert pt.status == "optimal"
    own = est.solution
    ref = _numpy_force(est, plant, el, p, own.commands, d.excitation.fs)
    assert np.abs(own.force - ref).max() <= 1e-9 * float(np.abs(ref).max())


def test_estimate_is_at_or_above_the_bound(seat, solved):
    _, bound, *_ = seat
    b = bound(EPS)
    assert b.status == "optimal" and b.kind == "bound"
    assert solved.tfe >= b.tfe
    # and below the damper switched off for the whole window when that holds ε
    off = seat[0].simulate(np.zeros(seat[0].n_commands))
    if off.travel <= EPS:
        assert solved.tfe <= off.tfe


def test_infeasible_epsilon_is_reported(seat):
    est, bound, plant, el, p, d = seat
    # the warm-up cut to one sample: sample 1's deflection follows from rest alone (the
    # command of sample 0 acts from sample 1 on), so an ε below it holds for no current
    m, e = d.base_motion(), d.excitation
    win = RecordWindow.of_record(
        m.displacement, m.velocity, m.acceleration, e.fs, 1.0 / e.fs, d.weighting, 0.1
    )
    short = ElementEstimate(plant, el, p, win, d.timing, 1, est.rest, 0.025, "semi-active")
    d1 = abs(short.simulate(np.zeros(short.n_commands)).deflection[1])
    assert d1 > 0
    pt = short.solve(0.5 * d1)
    assert pt.status == "infeasible" and pt.tfe is None and pt.kind == "estimate"
    assert "before any command acts" in pt.message
    # and where the relaxed bound is infeasible the estimate is too (a box of ±1 mN)
    tiny = ElementEstimate(
        plant, el, p, win, d.timing, 1, est.rest, 0.025, "semi-active",
        bound=lambda eps: LinearLimit(
            force_model(plant), win, LoopTiming(e.fs, 0.0), (-1e-3, 1e-3), 0.025
        ).solve(eps),
    )  # fmt: skip
    pt = tiny.solve(2.0 * d1)
    assert pt.status == "infeasible" and "relaxed bound" in pt.message


def test_active_seat_estimate_on_its_valve_commands(seat):
    """The muscle pair's two pressure commands (0–6 bar) drive its first-order pressure
    dynamics: the estimate keeps them in range, holds ε and stays above the bound."""
    _, _, _, _, _, d = seat
    m, e = d.base_motion(), d.excitation
    win = RecordWindow.of_record(
        m.displacement, m.velocity, m.acceleration, e.fs, WARMUP, d.weighting, LENGTH
    )
    loop = d.closed_loop("active")
    el = d.system("active").element
    p = el.parameter_vector()
    est = ElementEstimate(
        loop.plant, el, p, win, d.timing, loop.substeps, loop.rest_command(), 0.025, "active",
        starts=1, iterations=50,
    )  # fmt: skip
    pt = est.solve(EPS)
    assert pt.status == "optimal" and pt.kind == "estimate"
    lo, hi = el.input_bounds()
    assert pt.commands.shape == (est.n_commands, 2)
    assert np.all(pt.commands >= lo - 1e-6) and np.all(pt.commands <= hi + 1e-6)
    assert pt.travel <= EPS * (1 + 1e-9)
    box = el.force_box(EPS, 1.0, p)  # the pair's static range: the speed is unused
    b = LinearLimit(force_model(loop.plant), win, LoopTiming(e.fs, 0.0), box, 0.025).solve(EPS)
    assert b.status == "optimal" and pt.tfe >= b.tfe
    rest = est.simulate(np.tile(est.rest, (est.n_commands, 1)))  # both muscles at the bias
    assert pt.tfe < rest.tfe


def test_cli_both_kinds_json(tmp_path, capsys):
    """``workbench limit --kind both --json``: the bound's points then the estimate's at
    the same ε, each numbered from 1, the issue's keys only, nothing else on stdout."""
    text = (ROOT / "designs" / "seat_x_AT1x.toml").read_text()
    spectrum = (ROOT / "data" / "spectra" / "AT1x.csv").resolve()
    text = text.replace('"../data/spectra/AT1x.csv"', f'"{spectrum}"')
    text = re.sub(r"duration = 130\.0", "duration = 3.0", text)
    text = re.sub(r"transient = 10\.0", "transient = 1.0", text)
    text = text.replace('"../data/actuators/', f'"{(ROOT / "data" / "actuators").resolve()}/')
    path = tmp_path / "short.toml"
    path.write_text(text)
    args = ["-q", "limit", str(path), "--system", "semi-active", "--kind", "both"]
    args += ["--points", "2", "--starts", "1", "--iterations", "30"]
    args += ["--window", "1.1", "--json"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"system", "window_s", "points"} and doc["window_s"] == pytest.approx(1.1)
    kinds = [p["kind"] for p in doc["points"]]
    assert kinds == ["bound", "bound", "estimate", "estimate"]
    assert [p["point"] for p in doc["points"]] == [1, 2, 1, 2]
    for b, e in zip(doc["points"][:2], doc["points"][2:], strict=True):
        assert set(e) == {"point", "epsilon", "tfe", "travel", "status", "kind"}
        assert e["epsilon"] == b["epsilon"] and e["status"] in ("optimal", "infeasible", "failed")
    loose_b, loose_e = doc["points"][1], doc["points"][3]
    assert loose_e["status"] == "optimal" and loose_e["tfe"] >= loose_b["tfe"]
