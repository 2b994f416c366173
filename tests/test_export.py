"""Export of a controller to C: the compiled code against the workbench's own closed loop.

The exported C is compiled with the machine's compiler and driven with the measurements
of a recorded closed-loop simulation. Where the workbench's closed loop knows nothing the
target cannot (ideal velocity sensor, an element inverse free of internal state), every
command must equal the closed loop's own to 1e-9 relative. Where the target must
estimate (an accelerometer integrated by the exported filter, the Bouc–Wen observer),
the compiled code must equal an independent reference (a closed-form first-order-hold
filter; the workbench policy evaluated by CasADi) to 1e-9, and stay within a stated
distance of the continuous-time closed loop.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from workbench.actuators.mr_damper import BoucWenDamper
from workbench.cli import export as export_command
from workbench.closed_loop import ClosedLoop
from workbench.compensator import Compensator
from workbench.controller import ControlStrategy, VelocitySensor
from workbench.controller_structure import ControllerStructure
from workbench.errors import InputError, WorkbenchError
from workbench.export import (
    MAX_OBSERVER_SUBSTEPS,
    CompiledController,
    DigitalController,
    digital_controller,
    element_rate,
    export_controller,
    find_compiler,
    minimum_rate,
)
from workbench.sensors import SensorChain
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
AT1X = REPO / "designs" / "seat_x_AT1x.toml"
DURATION = 3.0  # s of simulated record: 1500 samples at the design's 500 Hz
ACTIVE_GAINS = (-5000.0, -3000.0)  # N/m, N s/m: stable, the muscles stay inside their limits
IDEAL_GAINS = (5000.0, -8000.0)
SEMI_GAINS = (-3000.0, -4000.0)


# -- fixtures -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def compiler() -> str:
    cc = find_compiler()
    if cc is None:
        if os.environ.get("CI"):
            pytest.fail(
                "no C compiler (cc or gcc) on the PATH and CI is set: the export test must run"
            )
        pytest.skip("no C compiler (cc or gcc) on the PATH: the exported C cannot be compiled")
    return cc


def _short(design):
    return replace(design, excitation=replace(design.excitation, duration=DURATION, transient=0.5))


def _ideal_velocity(design):
    """The design with every system's velocity measured ideally (no accelerometer)."""
    chain = SensorChain(VelocitySensor("ideal"))
    return replace(design, systems={n: replace(s, sensor=chain) for n, s in design.systems.items()})


@pytest.fixture(scope="module")
def at1x():
    """AT1x, short, with the seat velocity measured ideally: the export's policy against the
    closed loop's commands at the same measurements."""
    return _ideal_velocity(_short(load_design(AT1X)))


@pytest.fixture(scope="module")
def semi(tmp_path_factory):
    """AT1x with a [semi-active] MR damper: the published UTFSM Bouc–Wen fit (nominals)."""
    folder = tmp_path_factory.mktemp("semi")
    (folder / "bouc_wen.json").write_text(json.dumps({"model": "bouc_wen_modified"}))
    text = AT1X.read_text().replace('"../data/', f'"{REPO / "data"}/')
    a, b = text.index("\n[semi-active]\n"), text.index("\n[active]\n")
    text = text[:a] + text[b:]  # the design's own [semi-active] gives way to this one
    text += '\n[semi-active]\nelement = "bouc_wen.json"\nbandwidth_hz = 30.0\nsubsteps = 40\n'
    path = folder / "seat_x_semi.toml"
    path.write_text(text)
    return _ideal_velocity(_short(load_design(path)))


def _simulate(design, system: str, gains: tuple[float, float]):
    """The workbench's closed loop of ``system`` (as Design.closed_loop builds it, but in
    CasADi's virtual machine: a 3 s record does not repay the JIT's compile time), with
    noise-free sensors: the export gets the true signals."""
    spec = design.system(system)
    el = spec.element
    loop = ClosedLoop(
        design.plant(),
        design.excitation.fs,
        design.weighting,
        end_stops=design.suspension.end_stops,
        substeps=spec.substeps,
        system=system,
        strategy=ControlStrategy(el, el.parameter_vector()),
        sensor=spec.sensor,
        compiled=False,
        timing=design.timing,
    )
    m = design.base_motion()
    sim = loop.simulate(
        m.displacement, m.velocity, m.acceleration, transient=0.5, gains=gains, noise=False
    )
    return loop, sim


@pytest.fixture(scope="module")
def active_export(at1x, tmp_path_factory, compiler):
    out = tmp_path_factory.mktemp("active")
    return export_controller(at1x, "active", out, gains=ACTIVE_GAINS), CompiledController(out)


@pytest.fixture(scope="module")
def semi_export(semi, tmp_path_factory, compiler):
    out = tmp_path_factory.mktemp("semi_export")
    return export_controller(semi, "semi-active", out, gains=SEMI_GAINS), CompiledController(out)


def _assert_commands(actual: np.ndarray, reference: np.ndarray, element) -> None:
    """1e-9 relative, with 1e-9 of the input range as the floor for commands near zero."""
    lo, hi = element.input_bounds()
    np.testing.assert_allclose(actual, reference, rtol=1e-9, atol=1e-9 * float(np.max(hi - lo)))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


# -- the compiled controller against the workbench's closed loop --------------------------------
def test_active_export_gives_the_closed_loops_commands(at1x, active_export):
    _, sim = _simulate(at1x, "active", ACTIVE_GAINS)
    result, compiled = active_export
    # The co-contraction inverse needs the stroke only: no relative velocity, no observer.
    assert [s.name for s in result.measurements] == ["deflection", "seat_velocity"]
    assert result.observer_substeps == 0
    cmd, fa = compiled.run(np.column_stack([sim.deflection, sim.q1_dot]))
    ref = np.column_stack([sim.extra["u_p1c"], sim.extra["u_p2c"]])
    assert 0 < ref.min() and ref.max() < 600e3  # the record stays inside the valve limits
    _assert_commands(cmd, ref, at1x.system("active").element)
    np.testing.assert_allclose(fa, sim.extra["force_desired_N"], rtol=1e-9, atol=1e-9)
    header = (result.directory / f"{result.prefix}.h").read_text()
    P = result.prefix.upper()
    assert re.search(rf"#define {P}_RATE_HZ 500\.0 ", header)  # the design's [loop] rate
    assert re.search(rf"#define {P}_DELAY_S 0\.002 ", header)  # and its [loop] delay
    assert "2 ms from sampling" in header
    assert f"#define {P}_CMD_P1C_MAX 600000.0 " in header
    js = result.to_json()
    assert (js["k1"], js["k2"]) == ACTIVE_GAINS and js["rate_hz"] == 500.0
    frame = result.to_frame()
    assert list(frame["role"]) == ["measurement"] * 2 + ["command"] * 2
    assert list(frame["upper"][2:]) == [600e3, 600e3]


def test_accelerometer_chain_is_the_exact_foh_integral_of_the_sampled_acceleration(
    at1x, tmp_path, compiler
):
    spec = replace(at1x.system("ideal"), sensor=SensorChain(VelocitySensor("accelerometer", 0.1)))
    design = replace(at1x, systems={**at1x.systems, "ideal": spec})
    _, sim = _simulate(design, "ideal", IDEAL_GAINS)
    result = export_controller(design, "ideal", tmp_path, gains=IDEAL_GAINS)
    assert [s.name for s in result.measurements] == ["deflection", "seat_acceleration"]
    cmd, fa = CompiledController(tmp_path).run(np.column_stack([sim.deflection, sim.seat_acc]))
    # Independent reference: dv/dt = −ω v + a with a linear between samples, in closed form:
    # v[k] = φ v[k−1] + β0 a[k−1] + β1 a[k], φ = e^{−ωh}, β1 = (ωh − 1 + φ)/(ω² h),
    # β0 = (1 − φ)/ω − β1 (zero before the record).
    w, h = 2 * math.pi * 0.1, 1 / design.excitation.fs
    phi = math.exp(-w * h)
    b1 = (w * h - 1 + phi) / (w * w * h)
    b0 = (1 - phi) / w - b1
    v_ref = scipy.signal.lfilter([b1, b0], [1.0, -phi], sim.seat_acc)
    fa_ref = IDEAL_GAINS[0] * sim.deflection + IDEAL_GAINS[1] * v_ref  # eq. (4.14)
    np.testing.assert_allclose(fa, fa_ref, rtol=1e-9, atol=1e-9 * np.abs(fa_ref).max())
    u_ref = np.clip(-fa_ref, -2000.0, 2000.0)  # ideal actuator: command = element force = −F_a
    _assert_commands(cmd[:, 0], u_ref, spec.element)
    # Against the closed loop's continuous sensor (it integrates the true q̇1, the export
    # the sampled q̈1): measured 0.5 % rms of the desired force on this record.
    ref = sim.extra["force_desired_N"]
    assert _rms(fa - ref) < 0.02 * _rms(ref)


def test_semi_active_export_runs_the_bouc_wen_observer(semi, semi_export):
    loop, sim = _simulate(semi, "semi-active", SEMI_GAINS)
    result, compiled = semi_export
    assert [s.name for s in result.measurements] == [
        "deflection",
        "seat_velocity",
        "relative_velocity",
    ]
    meas = np.column_stack([sim.deflection, sim.q1_dot, sim.q1_dot - sim.qs_dot])
    cmd, fa = compiled.run(meas)
    ctrl = digital_controller(semi, "semi-active", SEMI_GAINS)
    assert ctrl.has_observer and ctrl.observer_substeps == result.observer_substeps > 1
    cmd_py, fa_py, states = ctrl.run(meas, return_states=True)
    _assert_commands(cmd, cmd_py, ctrl.element)  # compiled C = the policy in CasADi
    np.testing.assert_allclose(fa, sim.extra["force_desired_N"], rtol=1e-9, atol=1e-9)
    # Damper rule (docs/science.md §4): zero current wherever the desired element force −F_a
    # does not have the sign of the stroke velocity.
    idle = -fa * meas[:, 2] <= 0
    assert 0.2 < idle.mean() < 0.9 and np.all(cmd[idle, 0] == 0.0)
    # The observer against the closed loop's true Bouc–Wen state (y, z) before each sample:
    # measured 0.06 % (y) and 0.15 % (z) rms on this record.
    n = sim.t.size
    m = semi.base_motion()
    W = loop.drive(m.displacement, m.velocity, noise=False)
    after, _ = loop.simulator(n)(loop.initial_state(), W, np.array(SEMI_GAINS))
    before = np.hstack([loop.initial_state()[:, None], np.asarray(after)[:, :-1]])
    nx = loop.plant.nx
    iy = ctrl.state_names.index("observer_y")
    for j in range(2):
        true = before[nx + j]
        assert _rms(states[:, iy + j] - true) < 0.01 * _rms(true)
    # Commands against the closed loop's (which knew the true state): measured 0.56 % rms.
    ref = sim.extra["u_current"]
    assert _rms(cmd[:, 0] - ref) < 0.02 * _rms(ref)
    # Sub-step halving: twice the velocity range, twice the RK4 sub-steps, same commands.
    finer = digital_controller(semi, "semi-active", SEMI_GAINS, velocity_max=2 * ctrl.velocity_max)
    assert finer.observer_substeps >= 2 * ctrl.observer_substeps - 1
    np.testing.assert_allclose(finer.run(meas)[0], cmd_py, rtol=0, atol=1e-6)  # A


@pytest.mark.parametrize("system", ["active", "ideal", "semi-active"])
def test_out_of_range_commands_are_clipped_exactly_as_the_workbench_clips(
    system, request, tmp_path, compiler
):
    design = request.getfixturevalue("semi" if system == "semi-active" else "at1x")
    gains = {"active": ACTIVE_GAINS, "ideal": IDEAL_GAINS, "semi-active": SEMI_GAINS}[system]
    ctrl = digital_controller(design, system, gains)
    rng = np.random.default_rng(8)
    n = 400
    # Far beyond the ±25 mm stroke and the recorded velocities: most demands out of reach.
    # (velocities within the observer's range for the damper, whose observer integrates them)
    vmax = ctrl.velocity_max if ctrl.has_observer else 3.0
    meas = np.column_stack(
        [rng.uniform(-0.3, 0.3, n), rng.uniform(-vmax, vmax, n), rng.uniform(-vmax, vmax, n)]
    )[:, : len(ctrl.measurements)]
    export_controller(design, system, tmp_path, gains=gains, prefix="clip")
    cmd, fa = CompiledController(tmp_path).run(meas)
    _, _, states = ctrl.run(meas, return_states=True)
    # The workbench's own command (inverse, rule, saturation) at the same inputs.
    el = ctrl.element
    fn = el.functions()["command"]
    ns = len(el.states)
    s = (
        states[:, ctrl.state_names.index(f"observer_{el.states[0]}") :][:, :ns]
        if ctrl.has_observer
        else np.zeros((n, ns))
    )
    v = meas[:, 2] if ctrl.needs_velocity else np.zeros(n)
    ref = np.array(
        [np.asarray(fn(-fa[k], s[k], meas[k, 0], v[k], ctrl.parameters)).ravel() for k in range(n)]
    )
    lo, hi = el.input_bounds()
    at_lo, at_hi = ref == lo, ref == hi
    assert at_lo.any() and at_hi.any()  # both limits are reached
    np.testing.assert_array_equal(cmd[at_lo], ref[at_lo])  # exactly the limit
    np.testing.assert_array_equal(cmd[at_hi], ref[at_hi])
    _assert_commands(cmd, ref, el)
    assert np.all((cmd >= lo) & (cmd <= hi))


# -- the generated code ----------------------------------------------------------------------
def test_generated_code_is_clean_c99_without_heap_or_mutable_globals(
    active_export, semi_export, tmp_path, compiler
):
    for result, _ in (active_export, semi_export):
        sources = [result.directory / f"{result.prefix}{s}.c" for s in ("", "_core")]
        for src in sources:
            text = src.read_text()
            assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), src
            for line in text.splitlines():
                if line.startswith("static "):  # file scope: read-only tables or functions
                    assert line.startswith("static const ") or re.match(
                        r"static \w+ \w+\(", line
                    ), line
        proc = subprocess.run(
            [compiler, "-std=c99", "-Wall", "-pedantic", "-Werror", "-c", *map(str, sources)],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert proc.returncode == 0, proc.stderr
    # Two exports link into one program: every generated symbol carries its prefix.
    both = [
        str(r.directory / f"{r.prefix}{s}.c")
        for r, _ in (active_export, semi_export)
        for s in ("", "_core")
    ]
    proc = subprocess.run(
        [compiler, "-std=c99", "-shared", "-fPIC", *both, "-o", str(tmp_path / "both.so"), "-lm"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


# -- rates and the observer ----------------------------------------------------------------------
def test_element_rates_of_linear_lags_are_their_inverse_time_constants(at1x):
    muscle = at1x.system("active").element
    p = muscle.parameter_vector()
    tau = p[muscle.parameter_names.index("tau")]
    assert element_rate(muscle, p) == pytest.approx(1 / tau, rel=1e-9)  # dp/dt = (p_c − p)/τ
    ideal = at1x.system("ideal").element
    assert element_rate(ideal, ideal.parameter_vector()) == pytest.approx(2 * math.pi * 10.0)
    assert minimum_rate(at1x.system("ideal").bandwidth_hz) == pytest.approx(100.0)


def test_bouc_wen_rate_is_the_saturated_hysteresis_rate(semi):
    el = semi.system("semi-active").element
    p = el.parameter_vector()
    if not hasattr(el, "hysteresis_rate"):
        pytest.skip("the Bouc–Wen element does not state its hysteresis rate")
    # κ |ẋ − ẏ| on the loading branch (Spencer's law, ∂ż/∂z at z_s); the relative velocity
    # is a little below the stroke velocity there (ẏ > 0), at 0 A where κ is largest.
    kappa_v = float(el.hysteresis_rate(p, 0.0)) * 0.3
    assert 0.75 * kappa_v < element_rate(el, p, 0.3) < 1.05 * kappa_v


def test_an_observer_needing_too_many_substeps_is_refused(semi):
    spec = semi.system("semi-active")
    el = spec.element
    with pytest.raises(InputError, match=r"sub-steps.*expected at least"):
        DigitalController(
            el, el.parameter_vector(), spec.sensor, SEMI_GAINS, 500.0, 30.0, velocity_max=5.0
        )
    assert (
        MAX_OBSERVER_SUBSTEPS
        >= digital_controller(semi, "semi-active", SEMI_GAINS).observer_substeps
    )


# -- the command line: a stored front point, and every refusal -----------------------------------
def _cli(argv: list[str]) -> int:
    """``workbench export`` as cli.main runs a subcommand (errors → their exit code)."""
    parser = argparse.ArgumentParser(prog="workbench")
    export_command.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except WorkbenchError as err:
        print(f"workbench: error: {err}", file=sys.stderr)
        return err.exit_code


@pytest.fixture()
def front(tmp_path):
    """A stored front of the ideal system in the layout ``workbench pareto`` writes (its
    TFE and travel are not under test here: only that the export traces back to it)."""
    doc = {
        "design": "seat_x_AT1x",
        "system": "ideal",
        "study": {"digest": load_design(AT1X).digest()},
        "points": [
            {
                "point": 1,
                "k1": -20000.0,
                "k2": -4000.0,
                "tfe": None,
                "travel": None,
                "status": "optimal",
            },
            {
                "point": 2,
                "k1": 4000.0,
                "k2": -6500.0,
                "tfe": None,
                "travel": None,
                "status": "optimal",
            },
            {
                "point": 3,
                "k1": None,
                "k2": None,
                "tfe": None,
                "travel": None,
                "status": "infeasible",
            },
        ],
    }
    path = tmp_path / "pareto_ideal.json"
    path.write_text(json.dumps(doc))
    return path


def test_export_of_a_front_point_is_traced_to_the_front(front, tmp_path, capsys):
    out = tmp_path / "export"
    argv = ["export", str(AT1X), "--system", "ideal", "--point", "2", "--front", str(front)]
    assert _cli([*argv, "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)  # one JSON object on stdout
    assert (printed["k1"], printed["k2"], printed["point"]) == (4000.0, -6500.0, 2)
    meta = json.loads((out / "design_point.json").read_text())
    assert meta["point"] == 2 and (meta["k1"], meta["k2"]) == (4000.0, -6500.0)
    assert meta["front"]["front_sha256"] == hashlib.sha256(front.read_bytes()).hexdigest()
    assert meta["design_digest"] == load_design(AT1X).digest()
    for name, digest in meta["files"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest
    prefix = meta["prefix"]
    header = (out / f"{prefix}.h").read_text()
    assert f"#define {prefix.upper()}_K1 4000.0 " in header
    assert "point 2 of the stored front" in (out / "README.md").read_text()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--system", "passive", "--gains=1,2"], "passive seat has no controller"),
        (["--system", "ideal", "--point", "7"], "point 7 is not on the stored front"),
        (["--system", "ideal", "--point", "3"], "not 'optimal'"),
        (["--system", "active", "--point", "1"], "front is of system 'ideal'"),
        (["--system", "ideal", "--point", "1", "--gains=1,2"], "exactly one of"),
        (["--system", "ideal"], "exactly one of"),
        (["--system", "ideal", "--gains=1"], "expected two numbers"),
        (["--system", "ideal", "--gains=1,2", "--rate", "250"], "[loop] rate = 500 Hz"),
        (["--system", "ideal", "--gains=1,2", "--prefix", "9lives"], "not a C identifier"),
    ],
)
def test_refusals_exit_2_naming_the_problem(extra, message, front, tmp_path, capsys):
    argv = ["export", str(AT1X), *extra, "--front", str(front), "--out", str(tmp_path / "x")]
    assert _cli(argv) == 2
    captured = capsys.readouterr()
    assert message in captured.err
    assert captured.out == ""
    assert not (tmp_path / "x").exists()  # nothing written


@pytest.mark.parametrize(
    ("system", "rate", "message"),
    [
        ("ideal", 50.0, "at least 100 Hz"),
        ("active", 50.0, "at least 53.1 Hz"),
        ("semi-active", 100.0, "at least 300 Hz"),
    ],
)
def test_a_loop_rate_too_low_for_the_element_is_refused(system, rate, message, tmp_path, capsys):
    """The design's [loop] rate is the export's: below ten times the element's bandwidth
    (its observer's needs for the damper) the export is refused, exit 2."""
    text = AT1X.read_text().replace('"../data/', f'"{REPO / "data"}/')
    text = text.replace("rate = 500.0 ", f"rate = {rate} ").replace(
        "delay = 0.002 ", "delay = 0.02 "
    )
    path = tmp_path / "slow.toml"
    path.write_text(text)
    assert load_design(path).timing.rate == rate
    argv = ["export", str(path), "--system", system, "--gains=1,2", "--out", str(tmp_path / "x")]
    assert _cli(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_refusals_of_missing_or_foreign_fronts(front, tmp_path, capsys):
    base = ["export", str(AT1X), "--system", "ideal", "--point", "1", "--out", str(tmp_path / "x")]
    assert _cli([*base, "--front", str(tmp_path / "none.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    doc = json.loads(front.read_text())
    doc["study"]["digest"] = "0123456789ab"  # traced on another design
    other = tmp_path / "other.json"
    other.write_text(json.dumps(doc))
    assert _cli([*base, "--front", str(other)]) == 2
    assert "re-trace the front" in capsys.readouterr().err


def test_workbench_cli_registers_export():
    from workbench import cli

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if "export" not in sub.choices:
        pytest.skip("workbench.cli does not register workbench.cli.export yet")
    assert sub.choices["export"].get_default("func").__name__ == "cmd_export"


def test_a_voltage_driven_damper_exports_a_voltage_command(semi):
    # the command follows the element's input: Spencer's voltage form commands volts
    spec = semi.system("semi-active")
    volts = BoucWenDamper(input="voltage")
    ctrl = DigitalController(volts, volts.parameter_vector(), spec.sensor, SEMI_GAINS, 500.0, 30.0)
    assert [(c.name, c.unit, c.upper) for c in ctrl.commands] == [("voltage", "V", 1.0)]
    amps = DigitalController(
        spec.element, spec.element.parameter_vector(), spec.sensor, SEMI_GAINS, 500.0, 30.0
    )
    assert [(c.name, c.unit) for c in amps.commands] == [("current", "A")]


def test_a_filtered_controller_exports_its_filter_states(at1x, tmp_path, compiler):
    """Another controller structure (issue 18): the seat's velocity through a second-order
    low-pass, its acceleration through a first-order one, a first-order compensator on the
    deflection. The filters' and the compensator's states are in the exported struct, and
    the compiled step gives the closed loop's commands to 1e-9."""
    structure = ControllerStructure(
        ("deflection", "seat_velocity", "seat_acceleration"),
        (("seat_velocity", 2), ("seat_acceleration", 1)),
        Compensator("deflection", 1),
    )
    systems = dict(at1x.systems)
    systems["ideal"] = replace(systems["ideal"], controller=structure)
    design = replace(at1x, systems=systems)
    named = {
        "k_deflection": 5000.0,
        "k_seat_velocity": -8000.0,
        "k_seat_acceleration": -20.0,
        "k_c1": -2000.0,
        "f_seat_velocity": 40.0,
        "zeta_seat_velocity": 0.6,
        "f_seat_acceleration": 60.0,
        "f_c1": 3.0,
    }
    theta = tuple(named[n] for n in structure.parameter_names)
    spec = design.system("ideal")
    loop = ClosedLoop(
        design.plant(),
        design.excitation.fs,
        design.weighting,
        end_stops=design.suspension.end_stops,
        system="ideal",
        strategy=ControlStrategy(spec.element, spec.element.parameter_vector()),
        sensor=spec.sensor,
        compiled=False,
        timing=design.timing,
        controller=structure,
    )
    m = design.base_motion()
    sim = loop.simulate(
        m.displacement, m.velocity, m.acceleration, transient=0.5, gains=theta, noise=False
    )
    result = export_controller(design, "ideal", tmp_path, gains=theta, prefix="filtered")
    assert [s.name for s in result.measurements] == [
        "deflection",
        "seat_velocity",
        "seat_acceleration",
    ]
    ctrl = digital_controller(design, "ideal", theta)
    assert ctrl.state_names == (
        "filter_seat_velocity_0",
        "filter_seat_velocity_1",
        "filter_seat_acceleration",
        "compensator_0",
    )
    header = (tmp_path / "filtered.h").read_text()
    assert "#define FILTERED_N_STATE 4" in header
    assert "#define FILTERED_ZETA_SEAT_VELOCITY 0.6 " in header
    assert result.to_json()["parameters"]["f_seat_velocity"] == 40.0
    cmd, fa = CompiledController(tmp_path).run(ctrl.measurements_from(sim))
    ref = sim.extra["force_desired_N"]
    np.testing.assert_allclose(fa, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    _assert_commands(cmd[:, 0], sim.extra["u_force"], spec.element)
