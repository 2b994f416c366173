"""The segmented bound (workbench.limit.segments, issue 19): a sum of segment optima with
free starts and shares that add up to one is a valid bound of the whole window's, and
closes on it as the overlap grows; its segments solved by worker processes give the same
numbers."""

import numpy as np
import pytest

from workbench.actuators.ideal import IdealActuator
from workbench.body import BodyModel
from workbench.errors import InputError
from workbench.excitation import integrate
from workbench.limit import LinearLimit, RecordWindow, element_model
from workbench.limit.discrete import filter_states
from workbench.limit.parallel import solve_tasks
from workbench.limit.result import FreeStart
from workbench.limit.segments import SegmentedLimit, segment_parts
from workbench.plant import build_plant
from workbench.timing import LoopTiming

FS = 250.0  # Hz
TRANSIENT = 1.0  # s
F_MAX = 300.0  # N
EPS = 0.5e-3  # m: a quarter of the open loop's 2.25 mm travel, the bound binds


@pytest.fixture(scope="module")
def one_dof():
    """The 1-DOF seat of tests/test_limit.py on 8 s of seeded white noise, with a builder
    of its QP on any part of the window: the controller at half the plant rate, its delay
    2.4 plant samples (a split sample, and commands held from before a segment)."""
    rng = np.random.default_rng(3)
    motion = integrate(rng.normal(0.0, 1.0, int(8 * FS)), FS, highpass_hz=0.5, order=2)
    plant = build_plant(BodyModel((90.0,), ()), 15000.0, 1000.0)
    el = IdealActuator({"f_c": 10.0}, max_force=F_MAX)
    window = RecordWindow.of_record(
        motion.displacement, motion.velocity, motion.acceleration, FS, TRANSIENT, "Wd"
    )
    model = element_model(plant, el, el.parameter_vector())
    timing = LoopTiming(FS, 2.4 / FS, FS / 2)
    assert timing.divisor == 2 and timing.plant_delay[1] > 0

    def build(part, free_start):
        return LinearLimit(model, part, timing, (-F_MAX, F_MAX), None, "ideal", free_start)

    return window, build, timing


def test_shares_add_up_to_one_on_every_evaluated_sample():
    n, first = 2000, 250
    total = np.zeros(n)
    parts, h = segment_parts(first, n, 400, 60, 2)
    assert h == 60
    for lo, hi, shares, _ in parts:
        assert lo % 2 == 0  # every segment starts on the controller's grid
        total[lo:hi] += shares
    assert np.abs(total[first:] - 1.0).max() < 1e-12
    assert total[:first].max() == 0.0
    assert len(parts) == 5


def test_one_segment_is_the_window(one_dof):
    window, build, timing = one_dof
    whole = build(window, False).solve(EPS)
    seg = SegmentedLimit(window, build, 100.0, 1.0, timing.divisor).solve(EPS)
    assert whole.status == seg.status == "optimal"
    assert seg.tfe == pytest.approx(whole.tfe, rel=1e-9)


def test_segments_bound_the_window_and_close_on_it(one_dof):
    window, build, timing = one_dof
    whole = build(window, False).solve(EPS).tfe
    tfes = {}
    for overlap in (0.0, 0.4, 1.5):  # s
        pt = SegmentedLimit(window, build, 3.5, overlap, timing.divisor).solve(EPS)
        assert pt.status == "optimal" and pt.travel <= EPS * (1 + 1e-6)
        tfes[overlap] = pt.tfe
    # A bound: never above the whole window's optimum (to the solver's tolerance) ...
    assert max(tfes.values()) <= whole * (1 + 1e-6)
    # ... and within 2 % of it: measured 0.78 %, 0.61 % and 0.97 % below for overlaps of
    # 0, 0.4 and 1.5 s (not monotone: a wider ramp also counts more of the samples near
    # the free start). With 2 s segments the gap was 14 % without an overlap.
    gaps = {h: 1 - tfe / whole for h, tfe in tfes.items()}
    assert all(0 <= g < 0.02 for g in gaps.values())
    assert gaps[0.4] < gaps[0.0]


def test_free_start_optimum_resimulates_within_its_travel_limit(one_dof):
    window, build, _ = one_dof
    lo, hi = 500, 1250
    shares = np.ones(hi - lo)
    part = build(window.part(lo, hi, shares), True)
    pt = part.solve(EPS)
    assert pt.status == "optimal"
    # The re-simulation from the QP's own free start holds the bound it was solved for:
    # the free state, filter state and pre-inputs enter the simulation as in the QP.
    assert pt.travel == pytest.approx(EPS, rel=1e-6)


def test_workers_give_the_same_answers(one_dof):
    window, build, timing = one_dof
    seg = SegmentedLimit(window, build, 2.0, 0.4, timing.divisor)
    serial = solve_tasks(seg.tasks(EPS), "cvxpy", 1)
    parallel = solve_tasks(seg.tasks(EPS), "cvxpy", 2)
    assert [p.tfe for p in serial] == [p.tfe for p in parallel]


def test_bad_lengths_are_named(one_dof):
    window, build, _ = one_dof
    with pytest.raises(InputError, match="--segment"):
        SegmentedLimit(window, build, 0.0, 1.0)
    with pytest.raises(InputError, match="--overlap"):
        SegmentedLimit(window, build, 2.0, -1.0)
    with pytest.raises(InputError, match="cvxpy"):
        SegmentedLimit(window, build, 2.0, 1.0).solve(EPS, "collocation")
    with pytest.raises(InputError, match="two controller periods"):
        SegmentedLimit(window, build, 1.0 / FS, 1.0, 2)


def test_the_whole_optimum_cut_to_each_segment_is_feasible_there_and_costs_no_less(one_dof):
    """The bound's argument, term by term: the whole window's optimum, cut to a segment
    (its state, filter state and the inputs held before the segment's first command as the
    free start; its commands from the segment's first on the record's grid), is the same
    trajectory there, holds ε on every sample, and its share-weighted cost is at least the
    segment's optimum; the restricted costs add up to the whole optimum's."""
    window, build, timing = one_dof
    whole = build(window, False)
    opt = whole.solve(EPS)
    traj = whole.simulate(opt.commands)
    xf = filter_states(whole.filter, traj.acc)
    ue, ul = whole.inputs(opt.commands)
    seg = SegmentedLimit(window, build, 2.5, 0.5, timing.divisor)
    assert len(seg.parts) == 3
    total = 0.0
    for part, (lo, hi, shares, _) in zip(seg.parts, seg.bounds, strict=True):
        c0 = lo // timing.divisor
        assert lo % timing.divisor == 0
        cmds = opt.commands[c0 : c0 + part.n_commands]
        start = None
        if part.free_start:
            se, sl = part.pre_slots
            assert se.size and sl.size  # the delay reaches back past the first command
            start = FreeStart(traj.z[lo], xf[lo], np.concatenate([ue[lo + se], ul[lo + sl]]))
        cut = part.simulate(cmds, start)
        assert np.abs(cut.weighted - traj.weighted[lo:hi]).max() < 1e-9
        assert np.abs(cut.deflection - traj.deflection[lo:hi]).max() < 1e-12
        assert np.abs(cut.deflection[part.travel_from :]).max() <= EPS * (1 + 1e-6)
        cost = float(np.sum(shares * cut.weighted**2))
        best = part.solve(EPS)
        assert (best.tfe * part.aw_base) ** 2 * part.window.counted <= cost * (1 + 1e-6)
        total += cost
    assert np.sqrt(total / window.counted) / window.aw_base == pytest.approx(opt.tfe, rel=1e-9)
