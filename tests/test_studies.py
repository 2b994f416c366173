"""Design studies: the shipped designs, the paper's passive Table 1, and refused inputs."""

from pathlib import Path

import pytest

from workbench.errors import InputError
from workbench.excitation import synthesize
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
DESIGNS = REPO / "designs"

# Paper Table 1, passive column (90 kg): TFE and maximum travel (m).
TABLE1_PASSIVE = {"AT1x": (1.104, 5.3e-3), "AT2x": (1.132, 6.9e-3), "RV1x": (1.107, 0.2e-3)}


@pytest.mark.parametrize("name", sorted(TABLE1_PASSIVE))
def test_passive_seat_reproduces_the_papers_table_1(name):
    design = load_design(DESIGNS / f"seat_x_{name}.toml")
    s = design.simulate("passive").summary("max")
    tfe, travel = TABLE1_PASSIVE[name]
    assert s["tfe"] == pytest.approx(tfe, rel=0.03)
    assert s["travel"] == pytest.approx(travel, rel=0.20)
    assert s["anchors"] == "inertial" and s["weighting"] == "Wd"


def test_design_parameters_and_plant_interface():
    design = load_design(DESIGNS / "seat_x_AT1x.toml")
    assert set(design.parameters) == {
        "m1",
        "m2",
        "m3",
        "c12",
        "d12",
        "c2",
        "d2",
        "c23",
        "d23",
        "cs",
        "ds",
    }
    assert design.parameters["cs"] == 15000.0
    p = design.plant()
    for name in ("A", "Bs", "Ba", "C1", "D1s", "D1a", "C2", "D2s", "D2a"):
        assert hasattr(getattr(p, name), "shape")
    assert p.A.shape == (6, 6)


def test_vertical_example_uses_wk_and_a_five_mass_body():
    design = load_design(DESIGNS / "seat_z_example.toml")
    assert design.weighting == "Wk"
    assert design.plant().A.shape == (10, 10)
    s = design.simulate("passive").summary()
    assert 0.0 < s["tfe"] < 1.5 and s["travel_max"] < design.suspension.travel_limit


def test_same_study_same_numbers_other_seed_other_numbers():
    a = load_design(DESIGNS / "seat_x_AT1x.toml")
    b = load_design(DESIGNS / "seat_x_AT1x.toml")
    sa, sb = a.simulate().summary(), b.simulate().summary()
    assert sa["tfe"] == sb["tfe"] and sa["travel"] == sb["travel"]
    sc = a.with_seed(7).simulate().summary()
    assert sc["travel"] != sa["travel"]
    # TFE is set by the spectrum's shape: another realisation changes it by well under 3 %
    assert sc["tfe"] == pytest.approx(sa["tfe"], rel=0.03)


BASE = (DESIGNS / "seat_x_AT1x.toml").read_text()


def write(tmp_path, text, name="d.toml"):
    p = tmp_path / name
    p.write_text(text.replace('"../data/', f'"{REPO}/data/'))
    return p


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda s: s.replace('axis = "x"', 'axis = "x"\ncolour = "red"'), "colour"),
        (lambda s: s.replace("cs = 15000.0 ", "cz = 15000.0 "), r"cz|\[suspension\] cs"),
        (lambda s: s.replace("ds = 1000.0 ", ""), r"\[suspension\] ds: missing"),
        (
            lambda s: s.replace("duration = 130.0", 'duration = "long"'),
            r"duration: expected a number",
        ),
        (
            lambda s: s.replace("duration = 130.0", "duration = -5.0"),
            r"duration: -5.0 s is impossible",
        ),
        (lambda s: s.replace("fs = 500.0", "fs = 100.0"), r"fs: .*250"),
        (
            lambda s: s.replace("AT1x.csv", "nothing.csv"),
            r"spectrum: file .*nothing.csv does not exist",
        ),
        (lambda s: s.replace('preset = "seated_x_3dof"', 'preset = "robot"'), "unknown preset"),
        (lambda s: s.replace("occupant_mass = 90.0", "occupant_mass = 0.0"), "occupant_mass"),
        (lambda s: s.replace("seed = 1", "seed = 1.5"), "seed: expected an integer"),
        (lambda s: s.replace("travel_limit = 0.025", "travel_limit = 0"), "travel_limit"),
        (lambda s: s.replace('travel_kind = "max"', 'travel_kind = "median"'), "travel_kind"),
        (lambda s: s.replace("highpass_order = 2", "highpass_order = 1"), "highpass_order"),
        (lambda s: s.replace('anchors = "inertial"', 'anchors = "roof"'), "anchors"),
        (lambda s: s.replace("transient = 10.0", "transient = 200.0"), "transient"),
        (lambda s: s.replace('axis = "x"', 'axis = "w"'), "axis"),
        (lambda s: s.replace('axis = "x"', 'axis = "z"'), "preset 'seated_x_3dof' is for axis x"),
        (lambda s: s + "\n[excitation2]\n", "excitation2"),
        (lambda s: s.replace("[body]", "[body"), "not valid TOML"),
    ],
)
def test_refused_design_inputs_name_the_file_and_key(tmp_path, edit, match):
    path = write(tmp_path, edit(BASE))
    with pytest.raises(InputError, match=match) as info:
        load_design(path)
    assert str(path) in str(info.value)


def test_explicit_body_with_a_loose_mass_is_refused(tmp_path):
    text = BASE.replace(
        "preset = \"seated_x_3dof\"   # the paper's Fig. 5 topology, project's own parameters\n"
        "occupant_mass = 90.0        # kg (paper Table 1)\n",
        "masses = [30.0, 40.0, 10.0]\nlinks = [{a = 1, b = 2, c = 2.5e4, d = 500.0}]\n",
    )
    with pytest.raises(InputError, match="m3 is linked to nothing"):
        load_design(write(tmp_path, text))


def test_explicit_body_equals_the_preset(tmp_path):
    text = BASE.replace(
        "preset = \"seated_x_3dof\"   # the paper's Fig. 5 topology, project's own parameters\n"
        "occupant_mass = 90.0        # kg (paper Table 1)\n",
        "masses = [30.0, 40.0, 15.0]\nlinks = [{a = 1, b = 2, c = 25e3, d = 500.0}, "
        "{a = 2, b = 3, c = 8e3, d = 200.0}, {a = 2, c = 2e3, d = 150.0}]\n",
    )
    explicit = load_design(write(tmp_path, text))
    preset = load_design(DESIGNS / "seat_x_AT1x.toml")
    assert explicit.parameters == preset.parameters


def test_missing_design_file():
    with pytest.raises(InputError, match="does not exist"):
        load_design("designs/none.toml")


def test_measured_record_as_input(tmp_path):
    design = load_design(DESIGNS / "seat_x_AT1x.toml")
    e = design.excitation
    raw = synthesize(e.spectrum, e.duration, e.fs, rms=e.rms, seed=e.seed)  # before the high-pass
    csv = tmp_path / "rec.csv"
    csv.write_text("acc_g\n" + "\n".join(f"{a / 9.80665:.12g}" for a in raw))
    text = BASE.split("[excitation]")[0] + (
        '[excitation]\nrecord = "rec.csv"\ncolumn = "acc_g"\nunit = "g"\nfs = 500.0\n'
        "transient = 10.0\n"
    )
    rec = load_design(write(tmp_path, text))
    s_rec, s_syn = rec.simulate().summary(), design.simulate().summary()
    assert s_rec["tfe"] == pytest.approx(s_syn["tfe"], rel=1e-6)
    assert s_rec["travel"] == pytest.approx(s_syn["travel"], rel=1e-6)


def test_force_scale_scales_the_dampers_force_and_ds_leaves_the_passive_damper_out():
    """seat_x_AT2x [semi-active]: force_scale = 0.1 and ds = 0 (the MR damper replaces the
    passive damper). At any state the scaled Bouc–Wen and tanh forces are 0.1 × those of
    the shipped files, with the same hysteresis dynamics (ẏ and ż are invariant when α,
    c0, c1, k0 scale together); the loop's plant lacks exactly d_s = 1000 N s/m on the
    seat frame m1 = 30 kg: A[1, 1] and Bs[1] differ by d_s / m1."""
    import casadi as ca
    import numpy as np

    from workbench.actuators.registry import load_element

    design = load_design(DESIGNS / "seat_x_AT2x.toml")
    spec = design.system("semi-active")
    assert (spec.cs, spec.ds) == (None, 0.0)
    rng = np.random.default_rng(3)
    for element, shipped in (
        (spec.element, "utfsm_mr_damper.json"),
        (spec.nlp_element, "utfsm_mr_tanh.json"),
    ):
        ref = load_element(REPO / "data" / "actuators" / shipped, {"current_max": 1.0})
        p, q = ca.DM(element.parameter_vector()), ca.DM(ref.parameter_vector())
        for _ in range(5):
            s = ca.DM(rng.normal(size=len(element.states)) * 1e-3)
            u = ca.DM([rng.uniform(0.0, 1.0)])
            x, v = 0.01 * rng.normal(), 0.1 * rng.normal()
            f, g = float(element.force(s, u, x, v, p)), float(ref.force(s, u, x, v, q))
            assert abs(g) > 1.0 and f == pytest.approx(0.1 * g, rel=1e-12)
            if element.states:
                fn = ca.Function("ds", [], [element.dynamics(s, u, x, v, p)])
                gn = ca.Function("ds", [], [ref.dynamics(s, u, x, v, q)])
                np.testing.assert_allclose(fn()["o0"].full(), gn()["o0"].full(), rtol=1e-12)
    A, Bs = design.plant().A, design.plant().Bs
    loop = design.closed_loop("semi-active").plant
    dA, dB = A - loop.A, Bs - loop.Bs
    m1 = design.body.model.masses[0]
    assert m1 == 30.0
    assert dA[1, 1] == pytest.approx(-1000.0 / m1, rel=1e-12)
    assert abs(dB).max() == pytest.approx(1000.0 / m1, rel=1e-12)
    dA[1, 1] = 0.0
    assert not dA.any()


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("force_scale = 0.1 ", "force_scale = -0.1 ", r"\[semi-active\] force_scale"),
        ("ds = 0.0 ", "ds = -5.0 ", r"\[semi-active\] ds"),
        ("max_pressure = ", "force_scale = 0.5\nmax_pressure = ", r"force_scale"),
    ],
)
def test_refused_system_options(tmp_path, old, new, match):
    text = (DESIGNS / "seat_x_AT2x.toml").read_text()
    assert old in text
    path = write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(InputError, match=match) as info:
        load_design(path)
    assert str(path) in str(info.value)
