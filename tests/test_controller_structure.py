"""Controller structures (issue 18 item 1): signals, filters, their parameters and bounds.

Every structure is checked against an independent simulation written here in NumPy: a
1-DOF seat (mass on c_s, d_s to the base) with the ideal actuator's first-order force
lag, discretised exactly (one matrix exponential of the plant, the held command and the
base motion interpolated linearly within the sample, as the loop interpolates it), the
controller sampled at its rate with one controller period of delay, each filter the
zero-order-hold discretisation at the controller's period (scipy.linalg.expm), its
state read after the update. The workbench integrates by RK4 with enough substeps that
its error lies below 1e-9.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from workbench.actuators.ideal import IdealActuator
from workbench.cli import main
from workbench.closed_loop import ClosedLoop
from workbench.compensator import Compensator
from workbench.controller import ControlStrategy, VelocitySensor
from workbench.controller_structure import ControllerStructure
from workbench.errors import InputError
from workbench.plant import Plant
from workbench.timing import LoopTiming

M, CS, DS = 80.0, 15000.0, 500.0  # kg, N/m, N s/m
FC = 10.0  # Hz, the actuator's force lag
FS = 500.0  # Hz
N = 1000


def one_dof() -> Plant:
    """The 1-DOF seat as the loop's LFT plant (x = [q1, q̇1])."""
    A = np.array([[0.0, 1.0], [-CS / M, -DS / M]])
    Bs = np.array([[0.0, 0.0], [CS / M, DS / M]])
    Ba = np.array([[0.0], [1.0 / M]])
    C1 = np.array([[-CS / M, -DS / M]])
    D1s = np.array([[CS / M, DS / M]])
    D1a = np.array([[1.0 / M]])
    C2 = np.eye(2)
    D2s = np.array([[-1.0, 0.0], [0.0, 0.0]])
    D2a = np.zeros((2, 1))
    return Plant(A, Bs, Ba, C1, D1s, D1a, C2, D2s, D2a)


def record(seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth random base motion (m, m/s, m/s²), N samples."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) / FS
    qs, qd, qa = np.zeros(N), np.zeros(N), np.zeros(N)
    for f in (0.7, 1.9, 3.3, 6.1):
        a, ph = rng.uniform(0.002, 0.006), rng.uniform(0, 2 * math.pi)
        w = 2 * math.pi * f
        qs += a * np.sin(w * t + ph)
        qd += a * w * np.cos(w * t + ph)
        qa -= a * w * w * np.sin(w * t + ph)
    return qs, qd, qa


def workbench_run(structure, theta, rate=FS):
    loop = ClosedLoop(
        one_dof(),
        FS,
        "Wd",
        substeps=20,
        strategy=ControlStrategy(IdealActuator({"f_c": FC}, max_force=1e6), np.array([FC])),
        sensor=VelocitySensor("ideal"),
        compiled=False,
        timing=LoopTiming(FS, 1.0 / rate, rate),
        controller=structure,
    )
    qs, qd, qa = record()
    W = loop.drive(qs, qd, noise=False, qs_ddot=qa)
    _, out = loop.simulator(N)(loop.initial_state(), W, np.asarray(theta, dtype=float))
    rows = dict(zip(loop.output_names, np.array(out), strict=True))
    return rows


def zoh_filter(order: int, f: float, zeta: float, T: float):
    """(Ad, Bd, C) of the low-pass by expm of [[A, B], [0, 0]] T."""
    w = 2 * math.pi * f
    if order == 1:
        A, B, C = np.array([[-w]]), np.array([[w]]), np.array([[1.0]])
    else:
        A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
        B, C = np.array([[0.0], [w * w]]), np.array([[1.0, 0.0]])
    n = A.shape[0]
    blk = np.zeros((n + 1, n + 1))
    blk[:n, :n], blk[:n, n:] = A * T, B * T
    E = scipy.linalg.expm(blk)
    return E[:n, :n], E[:n, n:], C


def reference_run(signals, gains, filters=None, rate=FS, comp=None):
    """The independent simulation: rows seat_acc, deflection and the desired force.

    ``comp``: ``(signal, sections)``, each section ``(order, f, zeta, k, kd)``: the
    compensator's parallel sections, each the unit-DC low-pass of ``zoh_filter`` driven
    by the raw signal, its output k y_lp (+ kd 2ζ/ω ẏ_lp, the band-pass, for order 2)."""
    filters = filters or {}
    sections = [] if comp is None else comp[1]
    smats = [zoh_filter(o, f, z, 1.0 / rate) for o, f, z, _, _ in sections]
    sst = [np.zeros((m[0].shape[0], 1)) for m in smats]
    h, d = 1.0 / FS, int(round(FS / rate))
    wa = 2 * math.pi * FC
    # Z = [q1, q̇1, F_mass, qs, q̇s, dqs, dq̇s, u]: the base linear within the sample, u held
    Ac = np.zeros((8, 8))
    Ac[0, 1] = 1.0
    Ac[1, :3] = [-CS / M, -DS / M, 1.0 / M]
    Ac[1, 3:5] = [CS / M, DS / M]
    Ac[2, 2], Ac[2, 7] = -wa, wa
    Ac[3, 5] = Ac[4, 6] = 1.0
    E = scipy.linalg.expm(Ac * h)
    qs, qd, qa = record()
    mats = {s: zoh_filter(o, f, z, 1.0 / rate) for s, (o, f, z) in filters.items()}
    zst = {s: np.zeros((m[0].shape[0], 1)) for s, m in mats.items()}
    X = np.zeros(3)
    held = []  # h_i, the controller's output held at plant sample i
    acc, defl, fdes = np.zeros(N), np.zeros(N), np.full(N, np.nan)
    u_now = 0.0
    for i in range(N):
        a = (-CS * (X[0] - qs[i]) - DS * (X[1] - qd[i]) + X[2]) / M
        if i % d == 0:
            y = {
                "deflection": X[0] - qs[i],
                "relative_velocity": X[1] - qd[i],
                "seat_velocity": X[1],
                "seat_acceleration": a,
                "base_acceleration": qa[i],
            }
            f = 0.0
            for s, k in zip(signals, gains, strict=True):
                v = y[s]
                if s in mats:
                    Ad, Bd, C = mats[s]
                    zst[s] = Ad @ zst[s] + Bd * v
                    v = float((C @ zst[s])[0, 0])
                f += k * v
            for j, (o, fc, zc, kc, kdc) in enumerate(sections):
                Ad, Bd, _ = smats[j]
                sst[j] = Ad @ sst[j] + Bd * y[comp[0]]
                f += kc * sst[j][0, 0]
                if o == 2:
                    f += kdc * 2 * zc / (2 * math.pi * fc) * sst[j][1, 0]
            u_now = f
            fdes[i] = f
        held.append(u_now)
        u = held[i - d] if i - d >= 0 else 0.0  # one controller period of delay
        acc[i], defl[i] = a, X[0] - qs[i]
        j = min(i + 1, N - 1)
        Z = np.concatenate([X, [qs[i], qd[i], (qs[j] - qs[i]) / h, (qd[j] - qd[i]) / h, u]])
        X = (E @ Z)[:3]
    return acc, defl, fdes


CASES = [
    (("deflection",), {}, [-5000.0]),
    (("relative_velocity",), {}, [-800.0]),
    (("seat_velocity",), {}, [-1000.0]),
    (("seat_acceleration",), {}, [-20.0]),
    (("base_acceleration",), {}, [30.0]),
    (("deflection", "seat_velocity"), {"seat_velocity": (1, 8.0, None)}, [-4000.0, -900.0]),
    (("deflection", "seat_velocity"), {"deflection": (2, 6.0, 0.4)}, [-4000.0, -900.0]),
    (
        ("seat_velocity", "seat_acceleration", "base_acceleration"),
        {"seat_acceleration": (2, 15.0, 1.3), "base_acceleration": (1, 4.0, None)},
        [-1000.0, -15.0, 20.0],
    ),
]


def _theta(gains, filters):
    theta = list(gains)
    for _, (order, f, zeta) in filters.items():
        theta.append(f)
        if order == 2:
            theta.append(zeta)
    return theta


def _compare(signals, filters, gains, rate):
    structure = ControllerStructure(signals, tuple((s, o) for s, (o, _, _) in filters.items()))
    rows = workbench_run(structure, _theta(gains, filters), rate)
    acc, defl, fdes = reference_run(signals, gains, filters, rate)
    scale = np.abs(acc).max()
    assert scale > 0.1  # the record moves the seat
    assert np.abs(rows["seat_acc"] - acc).max() <= 1e-9 * scale
    assert np.abs(rows["deflection"] - defl).max() <= 1e-9 * np.abs(defl).max()
    at = np.isfinite(fdes)
    fd = rows["force_desired"][at]
    assert np.abs(fd - fdes[at]).max() <= 1e-9 * np.abs(fdes[at]).max()


@pytest.mark.parametrize("signals,filters,gains", CASES)
def test_structure_matches_independent_simulation(signals, filters, gains):
    _compare(signals, filters, gains, FS)


COMPENSATED = [
    # order 3 on the seat velocity (a pair and a first-order section), beside a filter
    (
        ("deflection", "seat_velocity"),
        {"deflection": (1, 9.0, None)},
        [-4000.0, -600.0],
        ("seat_velocity", [(2, 3.0, 0.5, -500.0, 300.0), (1, 20.0, None, -200.0, None)]),
    ),
    # order 2 on the deflection, ζ just above 1 (the exponential's Taylor branch near 1)
    (
        ("deflection", "seat_acceleration"),
        {},
        [-3000.0, -10.0],
        ("deflection", [(2, 5.0, 1.00001, 2000.0, -1500.0)]),
    ),
]


@pytest.mark.parametrize("signals,filters,gains,comp", COMPENSATED)
def test_a_compensator_matches_independent_simulation(signals, filters, gains, comp):
    signal, sections = comp
    order = sum(sec[0] for sec in sections)
    structure = ControllerStructure(
        signals,
        tuple((s, o) for s, (o, _, _) in filters.items()),
        Compensator(signal, order),
    )
    named = dict(zip(structure.signed_names, gains, strict=False))
    for s, (o, f, z) in filters.items():
        named[f"f_{s}"] = f
        if o == 2:
            named[f"zeta_{s}"] = z
    for i, (o, f, z, k, kd) in enumerate(sections, 1):
        named |= {f"f_c{i}": f, f"k_c{i}": k}
        if o == 2:
            named |= {f"zeta_c{i}": z, f"kd_c{i}": kd}
    assert set(named) == set(structure.parameter_names)
    theta = [named[n] for n in structure.parameter_names]
    rows = workbench_run(structure, theta)
    acc, _, fdes = reference_run(signals, gains, filters, FS, comp)
    assert np.abs(rows["seat_acc"] - acc).max() <= 1e-9 * np.abs(acc).max()
    assert np.abs(rows["force_desired"] - fdes).max() <= 1e-9 * np.abs(fdes).max()


def test_compensator_names_and_refusals():
    s = ControllerStructure(("deflection", "seat_velocity"), (), Compensator("seat_velocity", 3))
    assert s.parameter_names == (
        "k_deflection",
        "k_seat_velocity",
        "k_c1",
        "kd_c1",
        "k_c2",
        "f_c1",
        "zeta_c1",
        "f_c2",
    )
    assert s.n_states == 3 and s.units()["kd_c1"] == "N s/m"
    assert s.default_bounds((-3e5, 5e4), (-1e5, 1e4), 500.0)["k_c2"] == (-1e5, 1e4)
    with pytest.raises(InputError, match="cannot carry it"):
        s.default_bounds((-3e5, 5e4), (-1e5, 1e4), 2.0)
    with pytest.raises(InputError, match="'seat_velocity' is not fed back"):
        ControllerStructure(("deflection",), (), Compensator("seat_velocity", 2))
    with pytest.raises(InputError, match="order = 9"):
        Compensator("deflection", 9)


def test_filter_states_held_between_controller_samples():
    """The controller at half the plant rate: the filters update at its instants only."""
    signals, filters = ("deflection", "seat_velocity"), {"seat_velocity": (2, 12.0, 0.7)}
    _compare(signals, filters, [-4000.0, -900.0], FS / 2)


def test_names_units_and_default_bounds():
    default = ControllerStructure()
    assert default.is_default and default.parameter_names == ("k1", "k2")
    s = ControllerStructure(
        ("deflection", "seat_acceleration"), (("seat_acceleration", 2), ("deflection", 1))
    )
    assert s.parameter_names == (
        "k_deflection",
        "k_seat_acceleration",
        "f_deflection",
        "f_seat_acceleration",
        "zeta_seat_acceleration",
    )
    b = s.default_bounds((-3e5, 5e4), (-1e5, 1e4), 500.0)
    assert b["k_deflection"] == (-3e5, 5e4)
    assert b["f_deflection"] == (0.5, 125.0)
    assert b["zeta_seat_acceleration"] == (0.2, 2.0)
    assert s.units()["k_seat_acceleration"] == "N s2/m"


def test_bad_structures_are_named():
    with pytest.raises(InputError, match="unknown signal 'seat_jerk'"):
        ControllerStructure(("deflection", "seat_jerk"))
    with pytest.raises(InputError, match="'seat_velocity' is not fed back"):
        ControllerStructure(("deflection",), (("seat_velocity", 1),))
    with pytest.raises(InputError, match="order = 3"):
        ControllerStructure(("deflection",), (("deflection", 3),))


def test_seat_acceleration_needs_a_delay():
    with pytest.raises(InputError, match="algebraic loop"):
        ClosedLoop(
            one_dof(),
            FS,
            "Wd",
            strategy=ControlStrategy(IdealActuator({"f_c": FC}), np.array([FC])),
            sensor=VelocitySensor("ideal"),
            timing=LoopTiming(FS, 0.0),
            controller=ControllerStructure(("seat_acceleration",)),
        )


# -- the design file and the command line ---------------------------------------------------
REPO = Path(__file__).resolve().parents[1]
AT1X = REPO / "designs" / "seat_x_AT1x.toml"


def small_design(tmp_path, controller: str = "", name: str = "small.toml") -> Path:
    """The AT1x design on a 12 s record, its [ideal] system with a ``controller`` table."""
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace("duration = 130.0", "duration = 12.0").replace(
        "transient = 10.0", "transient = 2.0"
    )
    text = text.replace("[pareto]\n", "[pareto]\nspread_seeds = 1\n")
    a, b = text.index("\n[semi-active]\n"), text.index("\n[active]\n")
    text = text[:a] + text[b:]
    path = tmp_path / name
    path.write_text(text + controller)
    return path


def run_json(capsys, *args):
    code = main(list(args))
    out = capsys.readouterr().out
    return code, (json.loads(out) if code == 0 else None)


def test_a_reordered_pair_evaluates_as_the_default(tmp_path, capsys):
    """k_seat_velocity q̇1 + k_deflection (q1 − qs) is eq. 4.14 with its terms swapped: the
    same numbers (IEEE addition commutes), through --gains-file's named columns."""
    default = small_design(tmp_path)
    code, one = run_json(
        capsys, "evaluate", str(default), "--system", "ideal", "--gains=-3000,-1500", "--json"
    )
    assert code == 0 and one["parameters"] == {"k1": -3000.0, "k2": -1500.0}
    swapped = small_design(
        tmp_path, '\n[ideal.controller]\nsignals = ["seat_velocity", "deflection"]\n', "sw.toml"
    )
    gains = tmp_path / "g.csv"
    gains.write_text("k_deflection,k_seat_velocity\n-3000,-1500\n")
    code, many = run_json(
        capsys, "evaluate", str(swapped), "--system", "ideal", "--gains-file", str(gains), "--json"
    )
    assert code == 0
    r = many["results"][0]
    assert r["parameters"] == {"k_seat_velocity": -1500.0, "k_deflection": -3000.0}
    assert r["k1"] is None and r["status"] == one["status"] == "ok"
    for key in ("tfe", "travel", "travel_rms", "damping_min", "abscissa"):
        assert r[key] == one[key], key


def test_a_filtered_structure_evaluates_with_its_margins(tmp_path, capsys):
    design = small_design(
        tmp_path,
        '\n[ideal.controller]\nsignals = ["deflection", "seat_velocity", "seat_acceleration"]\n'
        "filter = { seat_velocity = { order = 2 }, seat_acceleration = { order = 1 } }\n",
    )
    gains = tmp_path / "g.csv"
    cols = "k_deflection,k_seat_velocity,k_seat_acceleration,f_seat_velocity,zeta_seat_velocity"
    gains.write_text(
        cols + ",f_seat_acceleration\n-3000,-1500,-5,40,0.7,30\n-3000,-1500,0,120,0.7,30\n"
    )
    code, doc = run_json(
        capsys, "evaluate", str(design), "--system", "ideal", "--gains-file", str(gains), "--json"
    )
    assert code == 0
    assert doc["parameters"] == cols.split(",") + ["f_seat_acceleration"]
    a, b = doc["results"]
    assert a["status"] == "ok" and a["tfe"] > 0 and a["damping_min"] >= 0.1
    # a second row: no acceleration feedback, the velocity's filter at the rate's quarter
    assert b["status"] == "ok" and b["parameters"]["k_seat_acceleration"] == 0.0
    assert b["tfe"] != a["tfe"]


def test_a_compensator_from_the_design_file_evaluates(tmp_path, capsys):
    design = small_design(
        tmp_path,
        '\n[ideal.controller]\nsignals = ["deflection", "seat_velocity"]\n'
        'compensator = { signal = "seat_velocity", order = 2 }\n',
    )
    gains = tmp_path / "g.csv"
    gains.write_text(
        "k_deflection,k_seat_velocity,k_c1,kd_c1,f_c1,zeta_c1\n-3000,-1500,-400,200,2.0,0.5\n"
    )
    code, doc = run_json(
        capsys, "evaluate", str(design), "--system", "ideal", "--gains-file", str(gains), "--json"
    )
    assert code == 0
    assert doc["controller"]["compensator"] == {"signal": "seat_velocity", "order": 2}
    (r,) = doc["results"]
    assert r["status"] == "ok" and r["parameters"]["kd_c1"] == 200.0


def test_bounds_of_the_parameters_in_design_bounds(tmp_path):
    from workbench.studies import load_design

    design = load_design(
        small_design(
            tmp_path,
            '\n[ideal.controller]\nsignals = ["deflection", "relative_velocity"]\n'
            "filter = { relative_velocity = { order = 1 } }\n",
        ).as_posix()
    )
    bounds = design.system("ideal").settings.bounds
    assert bounds == {
        "k_deflection": [-1e6, 5e4],  # the system's k1 bounds (from [pareto])
        "k_relative_velocity": [-1e5, 1e4],  # its k2 bounds
        "f_relative_velocity": [0.5, 125.0],  # [0.5, rate / 4] Hz
    }
    text = small_design(tmp_path).read_text()
    text += '\n[ideal.controller]\nsignals = ["deflection", "base_acceleration"]\n'
    text = text.replace(
        "max_force = 2000.0",
        "max_force = 2000.0\ndesign_bounds = { k_base_acceleration = [-50, 50] }",
    )
    path = tmp_path / "b.toml"
    path.write_text(text)
    got = load_design(path).system("ideal").settings.bounds
    assert got["k_base_acceleration"] == [-50.0, 50.0]
    assert got["k_deflection"] == [-1e6, 5e4]


@pytest.mark.parametrize(
    ("controller", "bounds", "gains", "message"),
    [
        ('signals = ["deflection", "seat_jerk"]', "", None, "unknown signal 'seat_jerk'"),
        (
            'signals = ["deflection"]\nfilter = { seat_velocity = { order = 1 } }',
            "",
            None,
            "'seat_velocity' is not fed back",
        ),
        ('signals = ["deflection"]\nfilter = { deflection = { order = 3 } }', "", None, "order"),
        ('signals = ["deflection"]\ngain = 3', "", None, "gain"),
        ('signals = ["deflection"]', "f_deflection = [1, 10]", None, "unknown name 'f_deflection'"),
        (
            'signals = ["deflection"]\nfilter = { deflection = { order = 1 } }',
            "f_deflection = [1, 300]",
            None,
            "half the controller's rate",
        ),
        (
            'signals = ["deflection", "seat_velocity"]\nfilter = { deflection = { order = 1 } }',
            "",
            "k_deflection,k_seat_velocity\n-3000,-1500\n",
            "missing column(s) ['f_deflection']",
        ),
        ('signals = ["seat_velocity", "deflection"]', "", "--gains", "--gains=K1,K2 is for"),
        (
            'signals = ["deflection"]\ncompensator = { signal = "seat_velocity", order = 2 }',
            "",
            None,
            "compensator: 'seat_velocity' is not fed back",
        ),
        (
            'signals = ["deflection"]\ncompensator = { signal = "deflection", order = 12 }',
            "",
            None,
            "order = 12",
        ),
    ],
)
def test_bad_input_is_named_with_exit_2(tmp_path, capsys, controller, bounds, gains, message):
    text = small_design(tmp_path).read_text() + f"\n[ideal.controller]\n{controller}\n"
    if bounds:
        text = text.replace(
            "max_force = 2000.0", f"max_force = 2000.0\ndesign_bounds = {{ {bounds} }}"
        )
    design = tmp_path / "bad.toml"
    design.write_text(text)
    args = ["evaluate", str(design), "--system", "ideal"]
    if gains == "--gains":
        args.append("--gains=-3000,-1500")
    else:
        path = tmp_path / "g.csv"
        path.write_text(gains or "k1,k2\n-3000,-1500\n")
        args += ["--gains-file", str(path)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_check_grid_is_refused_for_more_than_two_variables(tmp_path, capsys):
    design = small_design(
        tmp_path,
        '\n[ideal.controller]\nsignals = ["deflection", "seat_velocity", "seat_acceleration"]\n',
    )
    assert main(["pareto", str(design), "--system", "ideal", "--check-grid", "5"]) == 2
    err = capsys.readouterr().err
    assert "varies 3 decision variables" in err and "--check-random" in err


def test_four_signals_started_from_the_two_gain_answer_never_end_worse(tmp_path):
    """The issue's "contains it": on AT1x (a 12 s record, 2 s transient: a short window of
    the design's 130 s, for the suite's time), the semi-active seat with four signals
    (deflection, seat velocity, relative velocity, seat acceleration), each ε-point started
    from the 2-gain front's answer at that ε (the extra gains zero), ends no worse in exact
    TFE at no more travel. Measured: 0.8988 against 0.9165 at ε = 8 mm (−1.9 %)."""
    from workbench.studies import load_design

    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace("duration = 130.0", "duration = 12.0")
    text = text.replace("transient = 10.0", "transient = 2.0")
    text = text.replace("[pareto]\n", "[pareto]\nspread_seeds = 1\n")
    four = text.replace(
        "[active]\n",
        '[semi-active.controller]\nsignals = ["deflection", "seat_velocity", '
        '"relative_velocity", "seat_acceleration"]\n\n[active]\n',
        1,
    )
    (tmp_path / "two.toml").write_text(text)
    (tmp_path / "four.toml").write_text(four)
    two = load_design(tmp_path / "two.toml").pareto_problem("semi-active")
    p4 = load_design(tmp_path / "four.toml").pareto_problem("semi-active")
    assert p4.space.names == (
        "k_deflection",
        "k_seat_velocity",
        "k_relative_velocity",
        "k_seat_acceleration",
    )
    eps = 0.008
    (point,) = two.trace("semi-active", epsilons=[eps]).points
    assert point.status == "optimal"
    ans, _ = p4.solve_at(eps, [p4.scaled(np.array([point.k1, point.k2, 0.0, 0.0]))])
    assert ans is not None and ans.status == "ok"
    assert ans.travel <= eps
    assert ans.tfe <= point.tfe
    assert set(ans.parameters) == set(p4.space.names)


def test_linearised_margins_of_a_dynamic_controller_match_the_simulated_step():
    """The sampled loop's matrix with filter and compensator states and the acting command
    (the seat's acceleration) has the eigenvalues of the simulated step's Jacobian at rest (RK4 with
    20 substeps against the exact hold: to 1e-7)."""
    import casadi as ca

    from workbench.stability import LinearisedLoop

    structure = ControllerStructure(
        ("deflection", "seat_velocity", "seat_acceleration"),
        (("seat_velocity", 2), ("seat_acceleration", 1)),
        Compensator("deflection", 2),
    )
    named = {
        "k_deflection": -4000.0,
        "k_seat_velocity": -900.0,
        "k_seat_acceleration": -15.0,
        "k_c1": 1500.0,
        "kd_c1": -800.0,
        "f_seat_velocity": 12.0,
        "zeta_seat_velocity": 0.6,
        "f_seat_acceleration": 30.0,
        "f_c1": 4.0,
        "zeta_c1": 0.4,
    }
    theta = np.array([named[n] for n in structure.parameter_names])
    loop = ClosedLoop(
        one_dof(),
        FS,
        "Wd",
        substeps=20,
        strategy=ControlStrategy(IdealActuator({"f_c": FC}, max_force=1e6), np.array([FC])),
        sensor=VelocitySensor("ideal"),
        compiled=False,
        timing=LoopTiming(FS, 1.0 / FS),
        controller=structure,
    )
    step = loop._step
    nf = loop.n_feedback
    x = ca.SX.sym("x", loop.n_state)
    w = ca.DM.zeros(len(loop.input_rows))
    J = ca.Function("J", [x], [ca.jacobian(step(x, w, w, ca.DM(theta))[0][:nf], x[:nf])])
    z_sim = np.sort_complex(np.linalg.eigvals(np.array(J(loop.initial_state()))))
    z_lin = np.sort_complex(LinearisedLoop(loop).eigenvalues(theta))
    assert z_sim.size == z_lin.size == 3 + 1 + 3 + 2
    assert np.abs(z_sim - z_lin).max() < 1e-7


def test_an_evaluate_sweep_refuses_another_structure_by_name(tmp_path):
    from workbench.sweep import load_sweep

    design = small_design(
        tmp_path, '\n[ideal.controller]\nsignals = ["deflection", "relative_velocity"]\n'
    )
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'design = "{design.name}"\njob = "evaluate"\nsystems = ["ideal"]\n'
        "gains = [[-3000.0, -1500.0]]\n"
        '[vary]\n"body.occupant_mass" = [70.0, 90.0]\n'
    )
    with pytest.raises(InputError, match=r"\[ideal.controller\] feeds back"):
        load_sweep(sweep)


def test_the_robust_front_takes_every_parameter(tmp_path):
    """pareto --robust on a filtered structure: one NLP over the three parameters, shared by
    both occupants; every point keeps the margin in both and carries its parameters."""
    from workbench.robust import RobustProblem
    from workbench.studies import load_design

    design = load_design(
        small_design(
            tmp_path,
            '\n[ideal.controller]\nsignals = ["deflection", "seat_velocity"]\n'
            "filter = { seat_velocity = { order = 1 } }\n",
        )
    )
    problem = RobustProblem(design, "ideal", (70.0, 100.0), points=2, starts=1)
    assert problem.nv == 3
    front = problem.trace()
    ok = [p for p in front.points if p.status == "optimal"]
    assert ok
    for p in ok:
        assert set(p.parameters) == {"k_deflection", "k_seat_velocity", "f_seat_velocity"}
        assert math.isnan(p.k1)
        theta = np.array(list(p.parameters.values()))
        assert all(q.evaluator.keeps_margin(*theta) for q in problem.problems)
        assert max(p.travels) <= problem.travel_limit
