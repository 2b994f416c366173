"""Tests of workbench.identify.records: study validation, the simulation along records,
the published UTFSM fit's NRMSE (docs/science.md §5), recovery of known parameters from
synthetic records, the UTFSM fit itself, results and installation."""

from __future__ import annotations

import dataclasses
import json
from datetime import date
from pathlib import Path

import numpy as np
import pytest

from workbench.actuators.mr_damper import AlgebraicDamper, BoucWenDamper
from workbench.errors import InputError
from workbench.identify import identify_study
from workbench.identify.records import (
    fit_records,
    gauss_newton_covariance,
    install_fit,
    load_installed_fit,
    load_records,
    load_study,
    nrmse,
    record_substeps,
    simulate_force,
)
from workbench.provenance import PROVENANCE_KEYS, provenance, read_provenance

REPO = Path(__file__).resolve().parents[1]


def _study_text(
    model: str, records: list[tuple[str, float, str]], extra: str = "", data_root: str = "data"
) -> str:
    lines = [
        f'model = "{model}"',
        f'data_root = "{data_root}"',
        'columns = ["t", "x", "v", "F"]',
        'units = { x = "mm", v = "mm/s", F = "N" }',
        extra,
    ]
    for file, current, role in records:
        lines += ["[[records]]", f'file = "{file}"', f"current = {current}", f'role = "{role}"']
    return "\n".join(lines) + "\n"


def _sine_record(path: Path, amp_mm: float = 2.0, freq: float = 5.0, n: int = 200) -> None:
    t = np.arange(n) * 0.005
    x = amp_mm * np.sin(2 * np.pi * freq * t)
    v = np.gradient(x, t)
    f = 800.0 * v / 1e3 + 100.0 * np.tanh(v / 5.0)
    np.savetxt(path, np.column_stack([t, x, v, f]))


@pytest.fixture()
def tiny_study(tmp_path: Path) -> Path:
    (tmp_path / "data").mkdir()
    _sine_record(tmp_path / "data" / "a.txt")
    _sine_record(tmp_path / "data" / "b.txt", amp_mm=3.0)
    study = tmp_path / "tiny.toml"
    study.write_text(_study_text("mr_tanh", [("a.txt", 0.0, "fit"), ("b.txt", 0.5, "validate")]))
    return study


# -- refused input ------------------------------------------------------------------------
def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('model = "mr_tanh"', 'model = "magic"', "key 'model': unknown model 'magic'"),
        ('x = "mm"', 'x = "furlong"', "units.x.*unknown unit 'furlong'"),
        ('role = "validate"', 'role = "test"', "records\\[1\\].role.*b.txt"),
        ('role = "fit"', 'role = "validate"', "no record has role 'fit'"),
        ("current = 0.5", "current = 2.5", "records\\[1\\].current.*outside the input"),
        ('"t", "x", "v", "F"', '"t", "x", "v", "G"', "key 'columns': unknown column 'G'"),
        ("#", "bounds = { beta = [10.0, 1.0] }", "bounds.beta.*lower bound 10.0 > upper"),
        ("#", "fixed = { gamma_7 = 1.0 }", "fixed.gamma_7.*unknown parameter"),
        ("#", "bounds = { zeta = [0.0, 1.0] }", "bounds.zeta.*unknown parameter"),
        ("#", "colour = 3", "unknown key.*colour"),
        ("#", 'velocity = "psychic"', "key 'velocity'"),
        ("#", "starts = 0", "key 'starts'"),
    ],
)
def test_study_errors_name_the_file_and_key(tiny_study, tmp_path, old, new, message):
    text = "#\n" + tiny_study.read_text()  # '#' marks where top-level keys may go
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(InputError, match=message) as info:
        load_study(bad)
    assert "bad.toml" in str(info.value)


def test_record_errors_name_the_data_file_and_line(tiny_study, tmp_path):
    data = tmp_path / "data"
    rows = np.loadtxt(data / "a.txt")

    def check(rows_or_text, message):
        target = data / "a.txt"
        if isinstance(rows_or_text, str):
            target.write_text(rows_or_text)
        else:
            np.savetxt(target, rows_or_text)
        with pytest.raises(InputError, match=message) as info:
            load_records(load_study(tiny_study))
        assert "a.txt" in str(info.value)

    nan = rows.copy()
    nan[10, 3] = np.nan
    check(nan, "line 11: NaN")
    back = rows.copy()
    back[20, 0] = back[19, 0]
    check(back, "line 21: time")
    check(rows[:, :3], "line 1: 3 columns, expected 4")
    still = rows.copy()
    still[:, 1] = 0.5
    still[:, 2] = 0.0
    check(still, "no excitation")
    check("0 1 2 3\n0.005 1 2 x\n", "line 2: not a number")
    (data / "a.txt").unlink()
    with pytest.raises(InputError, match="record file not found.*a.txt"):
        load_records(load_study(tiny_study))


def test_missing_study_and_bad_toml(tmp_path):
    with pytest.raises(InputError, match=r"study file .*none\.toml does not exist"):
        load_study(tmp_path / "none.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("model = \n")
    with pytest.raises(InputError, match="broken.toml.*not valid TOML"):
        load_study(bad)


def test_fewer_samples_than_free_parameters_are_refused(tmp_path):
    # 6 samples, the 8 free parameters of mr_tanh's defaults: any fit would be exact
    (tmp_path / "data").mkdir()
    _sine_record(tmp_path / "data" / "a.txt", n=6)
    study = load_study(_write(tmp_path, _study_text("mr_tanh", [("a.txt", 0.5, "fit")])))
    with pytest.raises(InputError, match="study.toml.*6 evaluated samples.*8 free parameters"):
        fit_records(study, progress=lambda m: None)
    long = dataclasses.replace(study, options=dataclasses.replace(study.options, warmup=0.02))
    with pytest.raises(InputError, match="study.toml.*key 'warmup' = 0.02 s.*a.txt"):
        fit_records(long, progress=lambda m: None)  # 6 samples at 5 ms: 2 left


# -- the published fit, the integrator ------------------------------------------------------
@pytest.fixture(scope="module")
def utfsm(shared_data, repo):
    study = load_study(
        repo / "identification" / "utfsm_mr_damper.toml",
        data_root=shared_data / "mr_damper_utfsm",
    )
    return study, load_records(study)


def _published(records, velocity_column: bool = True):
    el = BoucWenDamper()
    recs = [dataclasses.replace(r, v=r.v_column) if velocity_column else r for r in records]
    sub = [record_substeps(el, r) for r in recs]
    return el, recs, sub


def test_published_fit_nrmse_is_0117(utfsm):
    # docs/science.md §5: the published UTFSM fit averages 0.117 over the 20 records when the
    # states start at y(0) = x(0), z(0) = 0 and the model is driven by the records as given
    _, records = utfsm
    el, recs, sub = _published(records)
    forces = simulate_force(el, el.parameter_vector(), recs, sub, threads=2)
    values = [nrmse(f, r.force) for f, r in zip(forces, recs, strict=True)]
    assert len(values) == 20
    assert np.mean(values) == pytest.approx(0.117, abs=5e-4)


def test_step_halving_leaves_the_nrmse_unchanged(utfsm):
    # one record per group at 0 A (the stiffest hysteresis): doubling the RK4 sub-steps
    # changes no NRMSE by more than 1e-4, while a single step per sample is far off
    _, records = utfsm
    el, recs, sub = _published([r for r in records if r.current == 0.0])
    p = el.parameter_vector()
    base = simulate_force(el, p, recs, sub)
    fine = simulate_force(el, p, recs, [2 * m for m in sub])
    coarse = simulate_force(el, p, recs, [1] * len(sub))
    for r, b, f, c in zip(recs, base, fine, coarse, strict=True):
        assert abs(nrmse(b, r.force) - nrmse(f, r.force)) < 1e-4
        if r.t[1] - r.t[0] > 2e-3:
            assert not abs(nrmse(c, r.force) - nrmse(b, r.force)) < 1e-2


# -- recovery of known parameters ----------------------------------------------------------
def _synthetic_study(tmp_path, shared_data, el, p_true, model, noise, seed, extra=""):
    """Records with the UTFSM 2 mm / 5 Hz motions and the force of a known model + noise."""
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    real = load_study(
        Path(__file__).parents[1] / "identification" / "utfsm_mr_damper.toml",
        data_root=shared_data / "mr_damper_utfsm",
    )
    chosen = [r for r in real.records if r.file.startswith("2mm5Hz")]
    real = dataclasses.replace(real, records=tuple(chosen), velocity="column")
    recs = load_records(real)
    sub = [record_substeps(el, r) for r in recs]
    forces = simulate_force(el, p_true, recs, sub)
    rng = np.random.default_rng(seed)
    for r, f in zip(recs, forces, strict=True):
        meas = f + noise * rng.standard_normal(f.size)
        np.savetxt(data / r.file, np.column_stack([r.t, r.x * 1e3, r.v * 1e3, meas]))
    study = tmp_path / f"synthetic_{model}.toml"
    study.write_text(
        _study_text(
            model,
            [(r.file, r.current, "fit") for r in recs],
            extra + "starts = 1\nreference = false\n",
        )
    )
    return load_study(study)


def _assert_recovered(result, truth: dict[str, float], sharp: tuple[str, ...]):
    for name, value in truth.items():
        if name in result.fixed:
            continue
        se = result.standard_errors[name]
        assert se is not None and se > 0
        if name in sharp:  # the errors are informative, not inflated
            assert se < 0.02 * abs(value), (name, se, value)
        assert abs(result.parameters[name] - value) < 3 * se, (
            name,
            result.parameters[name],
            value,
            se,
        )


def test_bouc_wen_fit_recovers_known_parameters(tmp_path, shared_data):
    el = BoucWenDamper()
    truth = el.parameter_vector()
    names = list(el.parameter_names)
    for name, factor in (("alpha_0", 1.1), ("c1_0", 0.9), ("beta_1", 0.9), ("k1", 1.2)):
        truth[names.index(name)] *= factor
    truth[names.index("k0")] = 0.0  # fits hold k0 = 0 by default
    study = _synthetic_study(tmp_path, shared_data, el, truth, "bouc_wen_modified", 5.0, 1)
    result = fit_records(study)
    assert result.converged
    _assert_recovered(result, dict(zip(names, truth, strict=True)), ("alpha_0", "c1_1", "beta_0"))


def test_tanh_fit_recovers_known_parameters(tmp_path, shared_data):
    el = AlgebraicDamper()
    truth = el.parameter_vector()
    names = list(el.parameter_names)
    truth[names.index("f0")] = 12.0
    truth[names.index("delta")] = 15.0
    truth[names.index("beta")] = 150.0
    study = _synthetic_study(tmp_path, shared_data, el, truth, "mr_tanh", 5.0, 2)
    result = fit_records(study)
    assert result.converged
    _assert_recovered(result, dict(zip(names, truth, strict=True)), ("c_1", "alpha_1", "beta"))


def test_covariance_is_textbook_with_equal_variances():
    # linear least squares y = X b + e: with one residual variance per block equal to the
    # pooled one, the sandwich is s² (XᵀX)⁻¹; an independent check by numpy's lstsq
    rng = np.random.default_rng(0)
    x = rng.standard_normal((60, 3))
    y = x @ np.array([1.0, -2.0, 0.5]) + 0.1 * rng.standard_normal(60)
    b, *_ = np.linalg.lstsq(x, y, rcond=None)
    r = x @ b - y
    s2 = float(r @ r) / (60 - 3)
    textbook = s2 * np.linalg.inv(x.T @ x)
    assert gauss_newton_covariance(r, x, [60]) == pytest.approx(textbook, rel=1e-12)
    # blocks whose noise differs: each block's variance enters with its own weight
    r2 = np.concatenate([r[:30], 10 * r[30:]])
    cov = gauss_newton_covariance(r2, x, [30, 30])
    h = np.linalg.inv(x.T @ x)
    share = 57 / 60
    mid = (r2[:30] @ r2[:30]) / (30 * share) * x[:30].T @ x[:30] + (r2[30:] @ r2[30:]) / (
        30 * share
    ) * x[30:].T @ x[30:]
    assert cov == pytest.approx(h @ mid @ h, rel=1e-12)


# -- the UTFSM fit ---------------------------------------------------------------------------
def test_utfsm_fit_beats_the_published_fit(utfsm):
    study, records = utfsm
    quick = dataclasses.replace(
        study, options=dataclasses.replace(study.options, starts=1, max_iter=60)
    )
    result = fit_records(quick, records)
    assert result.converged
    ref = result.reference_mean_nrmse()
    assert ref == pytest.approx(0.117, abs=5e-4)  # the published fit, same run, same code
    assert result.mean_nrmse() < ref
    assert result.mean_nrmse() < result.reference_mean_nrmse_same_input()
    assert result.integrator["step_halving_max_change"] < 1e-3


# -- results, installation, dispatch --------------------------------------------------------
def test_identify_study_writes_results_and_installs(tiny_study, tmp_path):
    out = tmp_path / "out"
    result = identify_study(tiny_study, out=out, progress=lambda m: None)
    for name in (
        "summary.json",
        "records.csv",
        "parameters.csv",
        "force_loops.png",
        "frequency_response.png",
        "report.md",
    ):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "mr_tanh"
    assert set(summary["parameters"]) == set(AlgebraicDamper().parameter_names)
    assert [r["file"] for r in summary["records"]] == ["a.txt", "b.txt"]
    assert summary["records"][1]["role"] == "validate"
    assert "reference_mean_nrmse" in summary and "status" in summary
    path = install_fit(result, tmp_path / "data")
    assert path == tmp_path / "data" / "actuators" / "tiny.json"
    installed = json.loads(path.read_text())
    assert installed["provenance"]["study"] == "tiny.toml"
    assert installed["provenance"]["data_files"] == ["a.txt", "b.txt"]
    assert installed["provenance"]["fitted_by"] == "workbench.identify.records"
    assert read_provenance(installed) == installed["provenance"]
    assert not {"source_study", "date", "status", "converged"} & set(installed)
    assert installed["mean_nrmse"] == pytest.approx(result.mean_nrmse())
    el = load_installed_fit(path)
    assert isinstance(el, AlgebraicDamper)
    assert el.parameter_vector() == pytest.approx(list(result.parameters.values()))


def test_old_and_new_provenance_keys_give_the_same_provenance():
    """A fitted actuator file with the old provenance keys (records writer and force-map
    writer) reads as the same provenance as one with the new ``provenance`` object."""
    records = [
        {"file": "a.txt:fit", "role": "fit", "current": 0.0, "nrmse": 0.1},
        {"file": "a.txt:validate", "role": "validate", "current": 0.0, "nrmse": 0.2},
        {"file": "b.txt", "role": "fit", "current": 0.5, "nrmse": 0.1},
    ]
    old = {
        "model": "mr_tanh",
        "parameters": {},
        "source_study": "s.toml",
        "date": "2026-12-12",
        "status": "Solve_Succeeded",
        "converged": True,
        "records": records,
    }
    new = {
        "model": "mr_tanh",
        "parameters": {},
        "provenance": provenance(
            "s.toml",
            ["a.txt", "a.txt", "b.txt"],
            "workbench.identify.records",
            "Solve_Succeeded",
            True,
            date(2026, 12, 12),
        ),
        "records": records,
    }
    assert read_provenance(old) == read_provenance(new) == new["provenance"]
    assert new["provenance"]["data_files"] == ["a.txt", "b.txt"]
    old_map = {
        "model": "tondu_lopez",
        "source": "m.toml on d.csv",
        "source_study": "m.toml",
        "data_file": "d.csv",
        "status": "Solve_Succeeded",
        "fit_by": "workbench.identify.force_map",
    }
    new_map = {
        "model": "tondu_lopez",
        "provenance": provenance(
            "m.toml", ["d.csv"], "workbench.identify.force_map", "Solve_Succeeded", True
        ),
    }
    got_old, got_new = read_provenance(old_map), read_provenance(new_map)
    assert got_old.pop("date") is None and got_new.pop("date") == date.today().isoformat()
    assert got_old == got_new
    # the shipped files carry the new keys only
    for path in (REPO / "data" / "actuators").glob("*.json"):
        document = json.loads(path.read_text())
        assert set(document["provenance"]) == set(PROVENANCE_KEYS), path.name
        assert not {"source", "source_study", "data_file", "fit_by", "date"} & set(document)


@pytest.mark.parametrize(
    "module, loader",
    [
        ("identify", "identify_study"),
        ("identify.records", "load_study"),
        ("identify.model_choice", "load_choice_study"),
        ("identify.force_map", "load_study"),
        ("identify.apparent_mass", "load_study"),
    ],
)
def test_a_study_that_is_not_text_is_refused_by_name(tmp_path, module, loader):
    """Every study loader refuses a file that is not UTF-8 text (a binary file given by
    mistake) and a folder with an InputError naming it, not a traceback."""
    import importlib

    load = getattr(importlib.import_module(f"workbench.{module}"), loader)
    path = tmp_path / "study.toml"
    path.write_bytes(b'model = "mr_tanh"\n\xff\xfe\x00 = 1\n')
    with pytest.raises(InputError, match=r"study\.toml.*not a text file"):
        load(path)
    with pytest.raises(InputError, match="is a folder"):
        load(tmp_path)
