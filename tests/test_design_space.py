"""The seat's own parameters as decision variables: the passive front (issue 16, item 1).

The passive front at one ε is checked against a brute-force search over c_s and d_s on
the same exact evaluator; its NLP derivatives against central differences of the same
simulation; the parametric loop bound to (c_s, d_s) against a loop built at them; the
margins' derivatives by the plant's parameters against central differences; bad
``design_bounds`` named with exit 2.
"""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.design_space import DesignSpace, parse_design_bounds
from workbench.errors import InputError
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
AT1X = REPO / "designs" / "seat_x_AT1x.toml"


@pytest.fixture(scope="module")
def short_design():
    """The AT1x design (with its [passive] design_bounds) on a 24 s record."""
    d = load_design(AT1X)
    return replace(d, excitation=replace(d.excitation, duration=24.0, transient=4.0), _motion=None)


@pytest.fixture(scope="module")
def passive_problem(short_design):
    return short_design.pareto_problem("passive", spread_seeds=1, starts=2)


def test_the_scaled_map_is_a_log_scale_for_the_seat_and_sinh_for_the_gains():
    space = DesignSpace.build(
        ((-1e5, 5e4), (-1e4, 1e3)), (("cs", 2000.0, 40000.0),), (15000.0, 1000.0)
    )
    assert space.names == ("k1", "k2", "cs")
    v = space.values([0.0, 1.0, 0.5])
    assert v[0] == pytest.approx(-1e5) and v[1] == pytest.approx(1e3)
    assert v[2] == pytest.approx(np.sqrt(2000.0 * 40000.0))  # the geometric mean
    assert space.scaled(v) == pytest.approx([0.0, 1.0, 0.5])
    h = 1e-6
    xi = np.array([0.3, 0.6, 0.4])
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = (space.values(xi + e) - space.values(xi - e))[j] / (2 * h)
        assert space.derivative(xi)[j] == pytest.approx(fd, rel=1e-6)


def test_the_bound_loop_gives_the_numbers_of_a_loop_built_at_those_values(short_design):
    d = short_design
    problem = d.pareto_problem("passive", spread_seeds=1)
    m = d.base_motion()
    motion = (m.displacement, m.velocity, m.acceleration)
    built = d.closed_loop("passive", suspension={"cs": 5000.0, "ds": 3000.0})
    built = built._copy(substeps=problem.exact_loop.substeps)  # those of the stiffest corner
    ref = built.simulate(*motion, d.excitation.transient)
    ev = problem.evaluate_theta(np.array([5000.0, 3000.0]))
    assert ev.design == {"cs": 5000.0, "ds": 3000.0}
    assert ev.tfe == pytest.approx(ref.tfe, rel=1e-9)
    assert ev.travel == pytest.approx(ref.travel.max, rel=1e-9)


def test_the_passive_nlp_derivatives_match_central_differences(passive_problem):
    f = passive_problem.shooting_function()
    xi = np.array([0.35, 0.6])
    _, J = f(xi)
    J = np.array(J)
    h = 1e-5
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (np.array(f(xi + e)[0]) - np.array(f(xi - e)[0])).ravel() / (2 * h)
        assert J[:, j] == pytest.approx(fd, rel=1e-4, abs=1e-9)


def test_the_passive_front_at_one_epsilon_beats_a_brute_force_search(passive_problem):
    """At ε = 4 mm: no (c_s, d_s) of a 13 x 13 geometric grid over the bounds, with a
    finer 9 x 9 grid about its best, evaluated on the same exact model, keeps the
    travel and has a TFE lower than the NLP's by more than 0.2 %."""
    eps = 0.004
    front = passive_problem.trace("passive", epsilons=[eps])
    (p,) = front.points
    assert p.status == "optimal" and p.travel <= eps
    assert set(p.parameters) == {"cs", "ds"} and p.k1 == 0 and p.k2 == 0
    space = passive_problem.space

    def best_of(cs_values, ds_values):
        best = (np.inf, None)
        for cs in cs_values:
            for ds in ds_values:
                ev = passive_problem.evaluate_theta(np.array([cs, ds]))
                if ev.status == "ok" and ev.travel <= eps and ev.tfe < best[0]:
                    best = (ev.tfe, (cs, ds))
        return best

    tfe, (cs, ds) = best_of(
        np.geomspace(space.lower[0], space.upper[0], 13),
        np.geomspace(space.lower[1], space.upper[1], 13),
    )
    fine, _ = best_of(np.geomspace(cs / 1.3, cs * 1.3, 9), np.geomspace(ds / 1.3, ds * 1.3, 9))
    assert p.tfe <= min(tfe, fine) * 1.002
    assert front.to_json()["bounds"] == {"cs": [2000.0, 40000.0], "ds": [100.0, 8000.0]}


def test_the_passive_front_of_damping_alone(short_design):
    from workbench.pareto import ParetoSettings

    s = short_design.passive_settings
    settings = replace(s, design_bounds=(("ds", 100.0, 8000.0),))
    assert isinstance(settings, ParetoSettings)
    d = replace(short_design, passive_settings=settings)
    problem = d.pareto_problem("passive", spread_seeds=1, starts=1)
    front = problem.trace("passive", epsilons=[0.005])
    (p,) = front.points
    assert set(p.parameters) == {"ds"}
    # c_s stays the design's; the TFE is that of an evaluation at the found d_s
    ref = d.closed_loop("passive", suspension={"ds": p.parameters["ds"]})
    ref = ref._copy(substeps=problem.exact_loop.substeps)
    m = d.base_motion()
    sim = ref.simulate(m.displacement, m.velocity, m.acceleration, d.excitation.transient)
    assert p.tfe == pytest.approx(sim.tfe, rel=1e-9)


def test_the_margin_derivatives_by_the_plant_parameters_match_central_differences(short_design):
    """DesignLoopMargins: the active loop's ζ_KS rows by (k1, k2, c_s, d_s)."""
    from workbench.plant import parameter_vector, symbolic_plant
    from workbench.stability import DesignLoopMargins

    d = short_design
    loop = d.closed_loop("active").with_parametric(symbolic_plant(d.body.model, d.body.anchors))
    names = list(symbolic_plant(d.body.model, d.body.anchors).names)
    p0 = parameter_vector(d.body.model, d.suspension.cs, d.suspension.ds)
    dlm = DesignLoopMargins(loop, p0, (names.index("cs"), names.index("ds")), [0.002, 0.007], 0.1)
    theta = np.array([-20000.0, -3000.0, 12000.0, 1500.0])
    J = dlm.jacobian(theta)
    steps = np.array([1.0, 0.1, 1.0, 0.1])
    for j in range(4):
        e = np.zeros(4)
        e[j] = steps[j]
        fd = (dlm.output(theta + e) - dlm.output(theta - e)) / (2 * steps[j])
        assert J[:, j] == pytest.approx(fd, rel=2e-3, abs=1e-9)
    # at the design's own parameters the rows are those of the fixed-plant margins
    fixed = d.gain_evaluator("active").constraints
    at0 = np.array([-20000.0, -3000.0, d.suspension.cs, d.suspension.ds])
    assert dlm.output(at0) == pytest.approx(fixed.output(at0[:2]), rel=1e-9)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"cx": [1, 2]}, "unknown name 'cx'"),
        ({"cs": [0, 40000]}, r"cs = \[0, 40000\] N/m; expected 0 < lower < upper"),
        ({"ds": [-5, 100]}, "expected 0 < lower < upper"),
        ({"ds": [800, 100]}, "expected 0 < lower < upper"),
        ({"ds": [100]}, r"expected \[lower, upper\]"),
        ({}, "expected a table of bounds"),
    ],
)
def test_bad_design_bounds_are_named(table, match):
    with pytest.raises(InputError, match=match):
        parse_design_bounds(table, "[passive] design_bounds")


def _cli(*args, cwd=REPO):
    return subprocess.run(
        [sys.executable, "-m", "workbench.cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_a_bad_name_in_design_bounds_exits_2_naming_it(tmp_path):
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace(
        "design_bounds = { cs = [2000.0, 40000.0]", "design_bounds = { kc = [2000.0, 40000.0]"
    )
    path = tmp_path / "d.toml"
    path.write_text(text)
    res = _cli("pareto", str(path), "--system", "passive", "--epsilon", "0.005")
    assert res.returncode == 2
    assert "[passive] design_bounds: unknown name 'kc'" in res.stderr
    assert "Traceback" not in res.stderr


def test_non_physical_design_bounds_exit_2(tmp_path):
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace("ds = [100.0, 8000.0] }", "ds = [0.0, 8000.0] }")
    path = tmp_path / "d.toml"
    path.write_text(text)
    res = _cli("evaluate", str(path))
    assert res.returncode == 2
    assert "ds = [0, 8000] N s/m; expected 0 < lower < upper" in res.stderr


def test_a_design_without_passive_bounds_and_bad_epsilons_exit_2(tmp_path):
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    start = text.index("[passive]")
    text = text[:start] + text[text.index("[semi-active]") :]
    path = tmp_path / "d.toml"
    path.write_text(text)
    res = _cli("pareto", str(path), "--system", "passive")
    assert res.returncode == 2 and "has no [passive] section" in res.stderr
    res = _cli("pareto", str(AT1X), "--system", "passive", "--epsilon", "6.47")
    assert res.returncode == 2 and "the values are in metres" in res.stderr
    res = _cli("pareto", str(AT1X), "--system", "passive", "--epsilon", "a,b")
    assert res.returncode == 2 and "--epsilon" in res.stderr


def test_the_passive_front_json_has_the_interface_keys(tmp_path):
    """``workbench pareto --system passive --epsilon --json``: bounds keyed by the varied
    names, every point with ``parameters`` and the statistics and ISO keys."""
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace("duration = 130.0", "duration = 24.0").replace(
        "transient = 10.0", "transient = 4.0"
    )
    text = text.replace("[pareto]\n", "[pareto]\nspread_seeds = 2\n")
    path = tmp_path / "d.toml"
    path.write_text(text)
    res = _cli(
        "pareto",
        str(path),
        "--system",
        "passive",
        "--epsilon",
        "0.004,0.006",
        "--json",
        "--out",
        str(tmp_path / "out"),
    )
    assert res.returncode == 0, res.stderr
    js = json.loads(res.stdout)
    assert js["bounds"] == {"cs": [2000.0, 40000.0], "ds": [100.0, 8000.0]}
    keys = {
        "parameters",
        "tfe_mean",
        "tfe_p95",
        "travel_mean",
        "travel_p95",
        "crest_factor",
        "vdv_ratio",
        "mtvv_ratio",
        "mtvv_aw",
        "vdv_aw",
        "rms_unweighted",
        "peak_acceleration",
    }
    assert [p["epsilon"] for p in js["points"]] == [0.004, 0.006]
    for p in js["points"]:
        assert keys <= set(p) and set(p["parameters"]) == {"cs", "ds"}
        assert p["travel"] <= p["epsilon"]
    assert js["points"][1]["tfe"] < js["points"][0]["tfe"]
    # the points of --epsilon never stand in for the traced front that compare reuses
    assert (tmp_path / "out" / "pareto_passive_epsilon.json").is_file()
    assert not (tmp_path / "out" / "pareto_passive.json").exists()


def test_the_best_passive_seat_at_the_calibrated_seats_travel_is_no_worse(short_design):
    """The calibrated seat (c_s 15 kN/m, d_s 1 kN s/m) lies within the bounds, so the best
    passive seat at its travel has at most its TFE (Table 1's baseline row)."""
    from workbench.compare import SystemRow, best_passive_rows

    d = replace(
        short_design,
        passive_settings=replace(short_design.passive_settings, spread_seeds=1, starts=1),
    )
    sim = d.simulate("passive")
    s = sim.summary("max")
    row = SystemRow("semi-active", s["tfe"], s["travel"], s["travel_rms"], 0.0, 0.0, 1)
    best = best_passive_rows(d, {"semi-active": row})["semi-active"]
    assert best.travel <= s["travel"]
    assert best.tfe <= s["tfe"] * (1 + 1e-9)
    assert set(best.parameters) == {"cs", "ds"} and best.label.startswith("best passive")


def test_the_demand_within_range_matches_a_sample_by_sample_count(short_design):
    """The fraction of the record whose demanded force the muscle pair can deliver at its
    stroke, against the element's force range evaluated at every sample directly."""
    from workbench.evaluation import demand_within_range

    d = short_design
    ev = d.gain_evaluator("active")
    sim = ev.simulate(-600000.0, -20000.0)  # far too stiff: demands beyond the pair
    frac = demand_within_range(ev.loop, sim)
    i0 = int(round(sim.transient * sim.fs))
    el, p = ev.loop.element, ev.loop.strategy.parameters
    demand = -sim.extra["force_desired_N"][i0:]
    ok = []
    for x, f in zip(sim.deflection[i0:][::7], demand[::7], strict=True):
        lo, hi = el.force_range(float(x), p)
        ok.append(lo - 1e-6 <= f <= hi + 1e-6)
    assert 0.0 < frac < 1.0
    assert frac == pytest.approx(np.mean(ok), abs=0.01)
    assert np.isnan(demand_within_range(d.gain_evaluator("semi-active").loop, sim))


def test_compare_evaluates_a_codesigned_point_on_the_seat_its_front_chose(short_design):
    """An active front that varied c_s: Table 1's row is the point's own seat (its TFE
    and travel, and c_s in its parameters), not the design's c_s = 15 kN/m."""
    from workbench.compare import compare

    spec = short_design.systems["active"]
    settings = replace(spec.settings, design_bounds=(("cs", 2000.0, 40000.0),), spread_seeds=2)
    d = replace(
        short_design,
        systems={"active": replace(spec, settings=settings)},
        passive_settings=replace(short_design.passive_settings, spread_seeds=2, starts=1),
    )
    front = d.pareto_problem("active", starts=1).trace("active", epsilons=[0.01])
    (p,) = front.points
    assert p.status == "optimal" and p.parameters["cs"] < 10000.0
    comp = compare(d, {"active": front})
    row = comp.rows["active"]
    assert row.parameters == {"cs": p.parameters["cs"]}
    assert row.tfe == pytest.approx(p.tfe, rel=1e-4)
    assert row.travel == pytest.approx(p.travel, rel=1e-4)
    stiff = d.gain_evaluator("active").simulate(p.k1, p.k2)  # the design's own c_s
    assert abs(stiff.tfe - p.tfe) > 1e-2
