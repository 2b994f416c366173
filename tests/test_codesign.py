"""Co-design (issue 18, item 2): the seat's c_s, d_s beside the controller's parameters.

On AT1x (a short window of the record, as the other pareto tests) the co-designed
semi-active point started from the controller-only answer ends no worse; the flat
direction of c_s and the deflection gain is detected where the force is commanded almost
exactly (a fast ideal actuator) and not where the element lags (the design's 10 Hz ideal
actuator), its measure checked against central differences of the same NLP functions;
the rule makes the answer unique; a bad ``design_bounds`` name exits 2 naming it.
"""

from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.pareto.flat import FLAT_TOL, flatness, penalty, reference_theta
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
AT1X = REPO / "designs" / "seat_x_AT1x.toml"
BOUNDS = "design_bounds = { cs = [2000.0, 40000.0], ds = [100.0, 8000.0] }"


def short_text(duration: str = "12.0", transient: str = "2.0") -> str:
    """The AT1x design on a short record (12 s, 2 s transient), one spread seed."""
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace("duration = 130.0", f"duration = {duration}")
    text = text.replace("transient = 10.0", f"transient = {transient}")
    return text.replace("[pareto]\n", "[pareto]\nspread_seeds = 1\n")


def ideal_design(tmp_path, bandwidth: float, name: str) -> Path:
    """The AT1x design on an 8 s record (2 s transient), its ideal actuator at a
    bandwidth (Hz) with c_s free."""
    text = short_text("8.0").replace(
        "bandwidth_hz = 10.0 ",
        f"bandwidth_hz = {bandwidth}\ndesign_bounds = {{ cs = [2000.0, 40000.0] }}\n# ",
    )
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    """The ideal actuator of 1 kHz with c_s free beside k1, k2: its ParetoProblem."""
    path = ideal_design(tmp_path_factory.mktemp("fast"), 1000.0, "fast.toml")
    return load_design(path).pareto_problem("ideal")


def test_the_codesigned_semi_active_point_is_no_worse_than_the_controller_only_one(tmp_path):
    """At ε = 8 mm: the semi-active seat with c_s, d_s free beside k1, k2, started from
    the controller-only answer (the design's c_s = 15 kN/m, its d_s = 0 as 1 N s/m),
    ends with a TFE no higher at no more travel. Measured: 0.676 at 7.99 mm against
    0.916 at 2.84 mm (the controller-only point cannot use the travel)."""
    text = short_text()
    (tmp_path / "two.toml").write_text(text)
    seat = "design_bounds = { cs = [2000.0, 40000.0], ds = [1.0, 8000.0] }"  # ds 0 ~ 1 N s/m
    code = text.replace("k2 = [-15000.0, 1500.0]", f"k2 = [-15000.0, 1500.0]\n{seat}\n#", 1)
    (tmp_path / "code.toml").write_text(code)
    two = load_design(tmp_path / "two.toml").pareto_problem("semi-active", starts=1)
    co = load_design(tmp_path / "code.toml").pareto_problem("semi-active", starts=1)
    assert co.space.names == ("k1", "k2", "cs", "ds")
    assert co.flat_index is None  # the damper cannot deliver a stiffness: no flat direction
    eps = 0.008
    only, _ = two.solve_at(eps, [two.scaled(np.array([-20000.0, -3000.0]))])
    assert only is not None and only.travel <= eps
    start = co.scaled(np.array([only.k1, only.k2, 15000.0, 1.0]))
    ans, _ = co.solve_at(eps, [start])
    assert ans is not None and ans.status == "ok"
    assert ans.travel <= eps
    assert ans.tfe <= only.tfe
    assert set(ans.design) == {"cs", "ds"} and set(ans.parameters) >= {"k1", "k2"}
    assert ans.tfe < 0.8 * only.tfe  # the softer seat is what the damper alone cannot give


def _fd_flatness(problem, theta):
    """‖d_cs + d_k1‖ / ‖d_cs‖ of [TFE / TFE, KS / L] by central differences of the NLP's
    own functions (the metrics of single shooting)."""
    space = problem.space
    tfe0, _ = problem.metrics(space.scaled(theta))

    def rows(th):
        tfe, ks = problem.metrics(space.scaled(th))
        return np.array([tfe / tfe0, ks / problem.travel_limit])

    cols = []
    for name in ("cs", "k1"):
        j = space.names.index(name)
        h = 20.0  # N/m
        e = np.zeros(space.size)
        e[j] = h
        cols.append((rows(theta + e) - rows(theta - e)) / (2 * h))
    return float(np.linalg.norm(cols[0] + cols[1]) / np.linalg.norm(cols[0]))


def test_the_flat_direction_is_detected_where_the_force_is_commanded(tmp_path, fast):
    """An ideal actuator of 1 kHz: c_s and −k1 one direction (≤ FLAT_TOL), the measure
    equal to central differences; the design's 10 Hz actuator lags: distinct (0.23)."""
    theta = reference_theta(fast)
    assert theta[0] == 0.0 and theta[2] == 15000.0  # gains zero, the design's c_s
    r = flatness(fast)
    assert r == pytest.approx(fast.flatness)
    assert r <= FLAT_TOL and fast.flat_index == 0
    assert r == pytest.approx(_fd_flatness(fast, theta), rel=1e-3)
    slow = load_design(ideal_design(tmp_path, 10.0, "slow.toml")).pareto_problem("ideal")
    r10 = slow.flatness
    assert r10 > 4 * FLAT_TOL and slow.flat_index is None
    assert r10 == pytest.approx(_fd_flatness(slow, reference_theta(slow)), rel=1e-3)


def test_the_rule_makes_the_answer_unique(fast):
    """Two starts on the line c_s − k1 = 20 kN/m (c_s 10 and 30 kN/m) end at the same
    (c_s, k1) and TFE to the tracer's tolerance (0.2 %); the penalty is ≤ μ. Measured on
    the 12 s window at ε = 8 mm: both at c_s = 2000 N/m (its lower bound), k1 −3083.6 and
    −3081.6 N/m, TFE 0.57267 and 0.57288, the same with μ = 0 (k1 −3083.7, −3081.7): the
    sampled loop's lagged stiffness is not quite the spring's (flatness 0.024) and its
    TFE prefers k1 along the line, so the rule's tie-break is not what decides here."""
    problem = fast
    assert problem.flat_index == 0
    eps = 0.008
    answers = []
    for cs in (10000.0, 30000.0):
        xi0 = problem.scaled(np.array([cs - 20000.0, -700.0, cs]))
        ans, _ = problem.solve_at(eps, [xi0])
        assert ans is not None and ans.travel <= eps
        answers.append(problem.theta_of(ans))
        assert penalty(problem, answers[-1]) <= problem.settings.flat_penalty
        answers[-1] = np.append(answers[-1], ans.tfe)
    a, b = answers
    assert a[0] == pytest.approx(b[0], rel=1e-2) and a[2] == pytest.approx(b[2], rel=1e-2)
    assert a[3] == pytest.approx(b[3], rel=2e-3)
    assert a[2] == pytest.approx(problem.space.lower[2], rel=1e-3)  # c_s at its lower bound


def test_a_design_bounds_name_of_neither_the_seat_nor_the_controller_exits_2(tmp_path, capsys):
    text = short_text() + (
        '\n[ideal.controller]\nsignals = ["deflection", "seat_velocity"]\n'
        "filter = { seat_velocity = { order = 1 } }\n"
    )
    text = text.replace(
        "max_force = 2000.0 ",
        "design_bounds = { cs = [2000.0, 40000.0], f_deflection = [1.0, 20.0] }\n"
        "max_force = 2000.0 ",
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["pareto", str(path), "--system", "ideal", "--epsilon", "0.008"]) == 2
    err = capsys.readouterr().err
    assert "[ideal] design_bounds: unknown name 'f_deflection'" in err
    assert "'cs', 'ds'" in err and "f_seat_velocity" in err
    assert "Traceback" not in err
