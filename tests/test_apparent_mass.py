"""Body model from an apparent-mass curve: the model, the fit, body files, refusals."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from workbench.body import BodyModel, Link, load_body_file, seated_x_3dof, seated_z_4dof
from workbench.cli import main
from workbench.errors import InputError
from workbench.identify import identify_study
from workbench.identify.apparent_mass import (
    MeasuredCurve,
    apparent_mass,
    fit_body,
    install_body,
    load_curve,
    load_study,
    transmissibility,
)
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "identification" / "body_x_apparent_mass.toml"
BODY_FILE = REPO / "data" / "bodies" / "body_x_apparent_mass.json"
DESIGN = (REPO / "designs" / "seat_x_AT1x.toml").read_text()
PRESET_LINES = (
    "preset = \"seated_x_3dof\"   # the paper's Fig. 5 topology, project's own parameters\n"
)


def numpy_response(
    body: BodyModel, f_hz: np.ndarray, anchors: str, interface: str, mass: int | None = None
) -> np.ndarray:
    """Independent reference: (C − ω² M + jω D) q = f with q_1 = 1 imposed, in NumPy."""
    m, d, c = body.matrices(0.0, 0.0)
    ca_, da_ = body.anchor_vectors()
    out = []
    for f in f_hz:
        w = 2 * np.pi * f
        z = c + 1j * w * d - w**2 * m
        anchor = ca_[1:] + 1j * w * da_[1:]
        rhs = -z[1:, 0] + (anchor if anchors == "cab" else 0.0)
        q = np.linalg.solve(z[1:, 1:], rhs)
        if mass is not None:
            out.append(q[mass - 2])
            continue
        row = z[0].copy()
        row[0] += w**2 * m[0, 0]  # the seat's links only, not its own inertia
        force = row[0] + row[1:] @ q
        if interface == "platform":
            force += np.sum(anchor * (1.0 - q))
        out.append(force / -(w**2))
    return np.array(out)


# -- the model -------------------------------------------------------------------------------
def test_low_frequency_apparent_mass_is_the_occupants_moving_mass():
    body = seated_x_3dof()  # m2 + m3 = 55 kg; c12 = 25, c2 = 2 kN/m
    m_platform = apparent_mass(body, [0.005], interface="platform")[0]
    assert abs(m_platform) == pytest.approx(55.0, rel=1e-5)  # the whole rig: Σ m_j
    assert abs(np.angle(m_platform)) < 1e-3
    # on the seat alone, the quasi-static inertia force splits between the seat (c12)
    # and the steering wheel (c2), both moving with the platform
    m_seat = apparent_mass(body, [0.005])[0]
    assert abs(m_seat) == pytest.approx(55.0 * 25e3 / (25e3 + 2e3), rel=1e-5)
    # a body without anchors: the seat carries everything
    free = BodyModel((20.0, 12.0, 30.0), (Link(1, 2, 9e4, 2e3), Link(2, 3, 1.6e5, 4e3)))
    assert abs(apparent_mass(free, [0.005])[0]) == pytest.approx(42.0, rel=1e-5)
    assert abs(transmissibility(body, [0.005])[0]) == pytest.approx(1.0, rel=1e-5)


@pytest.mark.parametrize(
    ("body", "anchors", "interface"),
    [
        (seated_x_3dof(), "cab", "seat"),
        (seated_x_3dof(), "cab", "platform"),
        (seated_x_3dof(), "inertial", "seat"),
        (seated_x_3dof(70.0), "cab", "seat"),
        (seated_z_4dof(), "cab", "seat"),
    ],
)
def test_response_and_resonance_match_an_independent_numpy_solve(body, anchors, interface):
    f = np.geomspace(0.1, 30.0, 600)
    model = apparent_mass(body, f, anchors=anchors, interface=interface)
    ref = numpy_response(body, f, anchors, interface)
    assert np.max(np.abs(model / ref - 1.0)) < 1e-9
    assert f[np.argmax(np.abs(model))] == f[np.argmax(np.abs(ref))]
    t_model = transmissibility(body, f, anchors=anchors)
    t_ref = numpy_response(body, f, anchors, interface, mass=body.n)
    assert np.max(np.abs(t_model / t_ref - 1.0)) < 1e-9


def test_resonance_of_a_single_mass_on_a_spring_damper():
    # M = m (c + jω d)/(c − ω² m + jω d): the peak near f_n = √(c/m)/2π, light damping
    body = BodyModel((10.0, 50.0), (Link(1, 2, 2.0e4, 50.0),))
    fn = np.sqrt(2.0e4 / 50.0) / (2 * np.pi)
    f = np.linspace(0.8 * fn, 1.2 * fn, 4001)
    m = apparent_mass(body, f)
    w = 2 * np.pi * f
    exact = 50.0 * (2.0e4 + 1j * w * 50.0) / (2.0e4 - w**2 * 50.0 + 1j * w * 50.0)
    assert np.max(np.abs(m / exact - 1.0)) < 1e-10
    assert f[np.argmax(np.abs(m))] == pytest.approx(fn, rel=2e-3)


# -- the fit ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def shipped_fit():
    return fit_body(load_study(STUDY), progress=lambda _msg: None)


def test_fit_recovers_the_known_parameters_within_3_standard_errors(shipped_fit):
    # the curve was generated from seated_x_3dof's own values with 3 % noise
    r = shipped_fit
    assert r.converged and r.identifiable
    true = seated_x_3dof().parameters()
    free = [p for p in r.parameters if p.free]
    assert [p.name for p in free] == ["m2", "m3", "c12", "d12", "c23", "d23", "c2", "d2"]
    for p in free:
        assert p.standard_error is not None and 0 < p.standard_error < 0.1 * p.value, p
        assert abs(p.value - true[p.name]) <= 3 * p.standard_error, p
        assert not p.at_bound
    assert r.value("m2") + r.value("m3") == pytest.approx(55.0, rel=1e-8)  # fix_total_mass
    assert r.value("m1") == 30.0  # the rigid seat: fixed
    # the residual's scale is the noise put in: 3 % and 0.03 rad
    assert 0.025 < r.residual_sigma < 0.035
    assert 0.025 < r.rms_phase_rad < 0.035
    assert r.nrmse_magnitude < 0.1 and r.nrmse_phase < 0.1
    # the random starts did not begin at the answer
    assert all(s["origin"].startswith("random") for s in r.starts)


def test_standard_errors_match_the_scatter_over_noise_realisations():
    # the SEs are the spread of the estimate: refit 6 fresh seeded realisations
    study = dataclasses.replace(load_study(STUDY), starts=2)
    base = load_curve(study)
    h = numpy_response(seated_x_3dof(), base.frequency_hz, "cab", "seat")
    values, ses = [], []
    for seed in range(6):
        e = np.random.default_rng(100 + seed).standard_normal((2, h.size))
        hm = h * np.exp(0.03 * (e[0] + 1j * e[1]))
        curve = MeasuredCurve("mc", "apparent_mass", base.frequency_hz, np.abs(hm), np.angle(hm))
        fit = fit_body(study, curve, progress=lambda _msg: None)
        values.append([fit.value(n) for n in ("c12", "d12", "c2")])
        ses.append([fit.standard_error(n) for n in ("c12", "d12", "c2")])
    true = np.array([25e3, 500.0, 2e3])
    rms_error = np.sqrt(np.mean((np.array(values) - true) ** 2, axis=0))
    ratio = rms_error / np.mean(ses, axis=0)
    assert np.all((ratio > 0.3) & (ratio < 2.0)), ratio  # 6 draws: a loose band around 1


def test_without_the_total_mass_the_fit_says_what_it_cannot_determine(tmp_path):
    study = dataclasses.replace(load_study(STUDY), fix_total_mass=False, starts=2)
    r = fit_body(study, progress=lambda _msg: None)
    assert not r.identifiable and r.condition_number > 1e6
    # m2 trades against c2, d2 (only (c12 + c2)/m2, (d12 + d2)/m2, m2/(m2 + m3) count)
    assert {"m2", "c2", "d2"} <= set(r.null_direction)
    assert r.standard_error("c2") > r.value("c2")  # huge, not hidden
    assert r.standard_error("c12") < 0.1 * r.value("c12")  # still determined
    assert "NOT IDENTIFIABLE" in r.report()
    # install_body refuses it (and, had Ipopt stopped short, the unconverged fit first)
    converged = dataclasses.replace(r, converged=True, status="Solve_Succeeded")
    for fit, match in ((converged, "undetermined: .*m2"), (r, "did not converge")):
        if fit is r and r.converged:
            continue
        with pytest.raises(InputError, match=f"body not installed: .*{match}") as info:
            install_body(fit, tmp_path / "bodies")
        assert str(STUDY) in str(info.value) and not (tmp_path / "bodies").exists()


def test_results_written_and_body_installed(tmp_path, shipped_fit):
    out = shipped_fit.write(tmp_path / "out")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["c12"] == pytest.approx(shipped_fit.value("c12"))
    assert (out / "response.png").stat().st_size > 10_000
    assert len(shipped_fit.to_frame()) == 76
    path = install_body(shipped_fit, tmp_path / "bodies")
    body = load_body_file(path, "x")
    assert body.parameters() == pytest.approx(shipped_fit.body.parameters())
    assert body.occupant_mass == 90.0
    provenance = json.loads(path.read_text())["provenance"]
    assert provenance["study"] == "body_x_apparent_mass.toml" and provenance["converged"]
    # the provenance keys every fitted file carries, then the body fit's own
    assert list(provenance)[:6] == [
        "study",
        "data_files",
        "date",
        "fitted_by",
        "status",
        "converged",
    ]
    assert provenance["data_files"] == ["seated_x_3dof_generated.csv"]
    assert provenance["fitted_by"] == "workbench.identify.apparent_mass"
    assert provenance["status"] == shipped_fit.status and "data_file" not in provenance
    shipped = json.loads(BODY_FILE.read_text())["provenance"]
    assert set(shipped) == set(provenance) and shipped["data_files"] == provenance["data_files"]


def test_shipped_body_file_is_the_fit_of_the_shipped_study(shipped_fit):
    body = load_body_file(BODY_FILE)
    assert body.parameters() == pytest.approx(shipped_fit.body.parameters(), rel=1e-6)


def test_identify_dispatches_on_apparent_mass(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(
        STUDY.read_text()
        .replace('"../data/', f'"{REPO}/data/')
        .replace("starts = 6 ", "starts = 2 ")
    )
    r = identify_study(study, out=tmp_path / "res", progress=lambda _msg: None)
    assert r.converged and (tmp_path / "res" / "report.md").is_file()


# -- designs naming a body file ---------------------------------------------------------------
def _design(tmp_path: Path, body_line: str, occupant_mass: float = 90.0) -> Path:
    text = (
        DESIGN.replace(PRESET_LINES, body_line + "\n")
        .replace("occupant_mass = 90.0", f"occupant_mass = {occupant_mass}")
        .replace("duration = 130.0", "duration = 30.0")
    )
    path = tmp_path / "d.toml"
    path.write_text(text.replace('"../data/', f'"{REPO}/data/'))
    return path


def _preset_as_file(tmp_path: Path) -> Path:
    b = seated_x_3dof()
    links = [
        {"a": lk.a, "c": lk.c, "d": lk.d} | ({} if lk.b is None else {"b": lk.b}) for lk in b.links
    ]
    doc = {"axis": "x", "masses": list(b.masses), "links": links, "occupant_mass": 90.0}
    path = tmp_path / "preset.json"
    path.write_text(json.dumps(doc))
    return path


def test_design_with_preset_file_builds_and_evaluates(tmp_path):
    reference = load_design(_design(tmp_path, 'preset = "seated_x_3dof"')).simulate().summary()
    # the preset written as a body file gives the same numbers
    same = load_design(_design(tmp_path, f'preset_file = "{_preset_as_file(tmp_path)}"'))
    assert same.body.model.parameters() == seated_x_3dof().parameters()
    assert same.simulate().summary()["tfe"] == pytest.approx(reference["tfe"], rel=1e-9)
    # the shipped fitted body, named relative to the repository
    fitted = load_design(_design(tmp_path, 'preset_file = "data/bodies/body_x_apparent_mass.json"'))
    assert fitted.body.preset_file == BODY_FILE
    assert fitted.body.model.parameters() == load_body_file(BODY_FILE).parameters()
    s = fitted.simulate().summary()
    assert np.isfinite(s["tfe"]) and np.isfinite(s["travel"])
    # within a few standard errors of the preset, the fitted body's TFE is close to it
    assert s["tfe"] == pytest.approx(reference["tfe"], rel=0.05)
    assert fitted.digest() != same.digest()
    # occupant_mass scales the file's body like a preset
    scaled = load_design(_design(tmp_path, f'preset_file = "{BODY_FILE}"', 75.0))
    assert scaled.body.model.masses[1] == pytest.approx(
        load_body_file(BODY_FILE).masses[1] * 75.0 / 90.0
    )


# -- refusals ------------------------------------------------------------------------------------
def _study(tmp_path: Path, edit=lambda s: s, csv: str | None = None) -> Path:
    text = STUDY.read_text().replace('"../data/', f'"{REPO}/data/')
    if csv is not None:
        (tmp_path / "c.csv").write_text(csv)
        text = text.replace(f'"{REPO}/data/apparent_mass/seated_x_3dof_generated.csv"', '"c.csv"')
    path = tmp_path / "s.toml"
    path.write_text(edit(text))
    return path


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda s: s.replace('magnitude = "kg"', 'magnitude = "lb"'), r"units.magnitude.*'lb'"),
        (lambda s: s.replace('frequency = "Hz"', 'frequency = "kHz"'), r"units.frequency"),
        (lambda s: s.replace('axis = "x"', 'axis = "z"'), r"axis: the study is for axis 'z'"),
        (lambda s: s.replace('preset = "seated_x_3dof"', 'preset = "robot"'), "unknown preset"),
        (
            lambda s: s.replace('preset = "seated_x_3dof"', 'preset_file = "nowhere.json"'),
            r"\[apparent_mass\] preset_file: .*nowhere.json: body file not found",
        ),
        (lambda s: s.replace("starts = 6", 'free = ["m1"]\nstarts = 6'), "m1 is the rigid seat"),
        (lambda s: s.replace("starts = 6", 'free = ["k9"]\nstarts = 6'), "unknown parameter 'k9'"),
        (lambda s: s.replace("m2 = [10.0, 80.0]", "m2 = [0.0, 80.0]"), r"bounds.m2"),
        (lambda s: s.replace("static_mass = 55.0", "static_mass = -1.0"), "static_mass"),
        (  # bounds m2 10..80, m3 3..40 kg: m2 + m3 = 500 kg is infeasible
            lambda s: s.replace("static_mass = 55.0", "static_mass = 500.0"),
            r"static_mass: 500 kg cannot be met .* sum to 13\.\.120 kg",
        ),
        (lambda s: s.replace('curve = "apparent_mass"', 'curve = "impedance"'), "curve"),
        (lambda s: s.replace('anchors = "cab"', 'anchors = "roof"'), "anchors"),
        (lambda s: s.replace("seed = 0", "seed = 0\ncolour = 1"), "colour: unknown key"),
    ],
)
def test_refused_study_inputs_name_the_file_and_key(tmp_path, edit, match):
    path = _study(tmp_path, edit)
    with pytest.raises(InputError, match=match) as info:
        load_study(path)
    assert str(path) in str(info.value)


def test_refused_curve_files(tmp_path):
    missing_column = "frequency_hz,apparent_mass_kg\n1.0,50.0\n2.0,60.0\n"
    with pytest.raises(InputError, match=r"missing column 'phase_deg'.*found") as info:
        load_curve(load_study(_study(tmp_path, csv=missing_column)))
    assert "c.csv" in str(info.value)
    not_numbers = "frequency_hz,apparent_mass_kg,phase_deg\n1.0,50.0,0.0\n2.0,abc,-5.0\n"
    with pytest.raises(InputError, match="row 2"):
        load_curve(load_study(_study(tmp_path, csv=not_numbers)))
    few = "frequency_hz,apparent_mass_kg,phase_deg\n1.0,50.0,0.0\n2.0,60.0,-5.0\n"
    with pytest.raises(InputError, match="cannot determine 8 parameters"):
        load_curve(load_study(_study(tmp_path, csv=few)))
    gone = _study(tmp_path, lambda s: s.replace("seated_x_3dof_generated.csv", "none.csv"))
    with pytest.raises(InputError, match="curve file not found"):
        load_curve(load_study(gone))


def test_cli_exit_code_2_on_bad_input(tmp_path, capsys):
    path = _study(tmp_path, lambda s: s.replace('phase = "deg"', 'phase = "grad"'))
    assert main(["identify", str(path)]) == 2
    assert "units.phase" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d | {"axis": "z"}, r"key 'axis': the body is for axis 'z', expected 'x'"),
        (lambda d: d | {"colour": "red"}, r"key 'colour': unknown"),
        (lambda d: {k: v for k, v in d.items() if k != "masses"}, r"key 'masses': missing"),
        (
            lambda d: d | {"links": [{"a": 1, "b": 2, "k": 1.0}]},
            r"links\[0\]': unknown key\(s\) \['links\[0\]\.k'\]",
        ),
        (lambda d: d | {"masses": [30.0, "heavy", 15.0]}, r"masses\[1\]"),
        (lambda d: d | {"masses": [30.0, -40.0, 15.0]}, r"m2 = -40.0 kg"),
        (lambda d: d | {"occupant_mass": -3.0}, r"occupant_mass = -3.0 kg"),
        (
            lambda d: d | {"links": [{"a": 1, "b": 2, "c": 2.5e4, "d": math.inf}]},
            r"d12 = inf N s/m; expected a finite value >= 0",
        ),
    ],
)
def test_refused_body_files_name_the_key(tmp_path, edit, match):
    doc = json.loads(BODY_FILE.read_text())
    path = tmp_path / "b.json"
    path.write_text(json.dumps(edit(doc)))
    with pytest.raises(InputError, match=match) as info:
        load_body_file(path, "x")
    assert str(path) in str(info.value)
    design = _design(tmp_path, f'preset_file = "{path}"')
    with pytest.raises(InputError, match=r"\[body\] preset_file"):
        load_design(design)


def test_design_refuses_a_missing_or_doubled_body_file(tmp_path):
    with pytest.raises(InputError, match=r"preset_file: 'nowhere.json' not found"):
        load_design(_design(tmp_path, 'preset_file = "nowhere.json"'))
    both = f'preset = "seated_x_3dof"\npreset_file = "{BODY_FILE}"'
    with pytest.raises(InputError, match="either preset or preset_file"):
        load_design(_design(tmp_path, both))
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InputError, match="not a JSON body file"):
        load_design(_design(tmp_path, f'preset_file = "{tmp_path / "bad.json"}"'))
    assert main(["evaluate", str(_design(tmp_path, 'preset_file = "nowhere.json"'))]) == 2


def test_seat_to_head_transmissibility_fit_in_db_and_radians(tmp_path):
    # with cab anchors, c12 ∥ c2 (and d12 ∥ d2) act alike on m2 in a transmissibility:
    # only their sums count, so c2, d2 are held at the preset's values here
    f = 0.25 * 2.0 ** (np.arange(76) / 12.0)
    h = numpy_response(seated_x_3dof(), f, "cab", "seat", mass=3)
    e = np.random.default_rng(5).standard_normal((2, f.size))
    hm = h * np.exp(0.03 * (e[0] + 1j * e[1]))
    rows = "\n".join(
        f"{a},{20 * np.log10(abs(b))},{np.angle(b)}" for a, b in zip(f, hm, strict=True)
    )
    (tmp_path / "t.csv").write_text("f,T_dB,phi_rad\n" + rows + "\n")
    (tmp_path / "t.toml").write_text(
        '[apparent_mass]\nfile = "t.csv"\ncurve = "transmissibility"\n'
        'mass = "head and upper trunk"\n'
        'columns = { frequency = "f", magnitude = "T_dB", phase = "phi_rad" }\n'
        'units = { magnitude = "dB", phase = "rad" }\npreset = "seated_x_3dof"\n'
        'free = ["m2", "m3", "c12", "d12", "c23", "d23"]\n'
        "static_mass = 55.0\nfix_total_mass = true\nstarts = 3\n"
    )
    r = fit_body(load_study(tmp_path / "t.toml"), progress=lambda _msg: None)
    assert r.converged and r.identifiable and r.study.mass == 3
    assert 0.025 < r.residual_sigma < 0.035  # the noise put in
    # the fitted curve is nearer the noise-free curve than the data are (3 %)
    err = np.log(transmissibility(r.body, f) / h)
    assert np.sqrt(np.mean(err.real**2 + err.imag**2)) < 0.01
