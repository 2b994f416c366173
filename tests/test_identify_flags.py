"""Tests of the flags of a record fit (parameters at a bound, poorly determined ones, the
fit status) through the result, its report and ``workbench identify --json``, of the
bounds it reports, and of the reference a study names (or does not)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from workbench.actuators.mr_damper import BoucWenDamper
from workbench.cli import main
from workbench.errors import InputError
from workbench.identify.records import (
    fit_records,
    load_records,
    load_study,
    nrmse,
    record_substeps,
    simulate_force,
)
from workbench.identify.records.fit import undetermined
from workbench.identify.records.result import AT_BOUND_RTOL, bound_side, poorly_determined

REPO = Path(__file__).resolve().parents[1]
QUIET = {"progress": lambda m: None}


def _sine_record(path: Path, amp_mm: float, n: int = 200) -> None:
    """A 5 Hz sine of the stroke (mm) and a viscous + friction force (N), 5 ms samples."""
    t = np.arange(n) * 0.005
    x = amp_mm * np.sin(2 * np.pi * 5.0 * t)
    v = np.gradient(x, t)
    f = 800.0 * v / 1e3 + 100.0 * np.tanh(v / 5.0)
    np.savetxt(path, np.column_stack([t, x, v, f]))


def _study(tmp_path: Path, extra: str = "", model: str = "mr_tanh") -> Path:
    """Two short records (one fitted at 0 A, one validating at 0.5 A) and their study."""
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    _sine_record(data / "a.txt", 2.0)
    _sine_record(data / "b.txt", 3.0)
    lines = [
        f'model = "{model}"',
        'data_root = "data"',
        'columns = ["t", "x", "v", "F"]',
        'units = { x = "mm", v = "mm/s", F = "N" }',
        "starts = 1",
        "threads = 1",
        extra,
    ]
    for file, current, role in (("a.txt", 0.0, "fit"), ("b.txt", 0.5, "validate")):
        lines += ["[[records]]", f'file = "{file}"', f"current = {current}", f'role = "{role}"']
    path = tmp_path / "flags.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


# the records' viscous slope is about 843 N s/m and beta fits near 4000 s/m: both pushed out
NARROW = "bounds = { c_0 = [900.0, 2000.0], beta = [0.0, 50.0] }"


# -- the rules ---------------------------------------------------------------------------------
def test_the_at_bound_rule_and_the_poorly_determined_rule():
    assert bound_side(900.0, 900.0, 2000.0) == "lower"
    assert bound_side(50.0000005, 0.0, 50.0) == "upper"  # Ipopt's relaxed bound: beyond it
    width = 1100.0
    assert bound_side(900.0 + 0.9 * AT_BOUND_RTOL * width, 900.0, 2000.0) == "lower"
    assert bound_side(900.0 + 2.0 * AT_BOUND_RTOL * width, 900.0, 2000.0) is None
    assert bound_side(1500.0, 900.0, 2000.0) is None
    # an infinite width: the tolerance is relative to max(1, |bound|)
    assert bound_side(-1e-6, -math.inf, 0.0) == "upper"
    assert bound_side(-1.0, -math.inf, 0.0) is None
    assert bound_side(1e6, -math.inf, math.inf) is None
    assert poorly_determined(1.0, 1.5) and poorly_determined(-1.0, 1.5)
    assert not poorly_determined(2.0, 1.5)
    assert not poorly_determined(0.0, None) and not poorly_determined(0.0, math.nan)
    assert poorly_determined(0.0, math.inf)


# -- a fit pushed to its bounds, end to end ----------------------------------------------------
def test_a_parameter_pushed_to_its_bound_is_flagged_in_json_report_and_stderr(tmp_path, capsys):
    study = _study(tmp_path, NARROW)
    out = tmp_path / "out"
    assert main(["identify", str(study), "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    js = json.loads(captured.out)
    # the interface keys stay, at_bound is added
    assert js["model"] == "mr_tanh" and js["status"] == "Solve_Succeeded"
    assert set(js["parameters"]) >= {"c_0", "beta"}
    assert [(r["file"], r["role"]) for r in js["records"]] == [
        ("a.txt", "fit"),
        ("b.txt", "validate"),
    ]
    assert all(isinstance(r["nrmse"], float) for r in js["records"])
    assert sorted(js["at_bound"]) == ["beta", "c_0"]
    assert js["parameters"]["c_0"] == pytest.approx(900.0, abs=1e-3)
    assert js["parameters"]["beta"] == pytest.approx(50.0, abs=1e-3)
    assert js["fit_status"].startswith("converged, 2 parameters at a bound")
    assert js["bounds"]["c_0"] == [900.0, 2000.0] and js["bounds"]["beta"] == [0.0, 50.0]
    assert "at_bound" in js["flag_rules"]
    # the stderr summary names them
    assert "at a bound: c_0 = 900" in captured.err and "beta = 50" in captured.err
    report = (out / "report.md").read_text()
    assert "fit status: **converged, 2 parameters at a bound" in report
    assert "| c_0 | 900 | N s/m |" in report
    rows = {
        line.split("|")[1].strip(): line for line in report.splitlines() if line.count("|") == 9
    }
    assert "at lower bound" in rows["c_0"] and "at upper bound" in rows["beta"]
    assert "at lower bound" not in rows["alpha_0"] and "at upper bound" not in rows["alpha_0"]
    assert "c_0, beta from the study's `bounds`" in report.replace("beta, c_0", "c_0, beta")
    params = (out / "parameters.csv").read_text().splitlines()
    assert params[0].split(",")[-4:] == ["lower", "upper", "at_bound", "poorly_determined"]


def test_a_model_choice_prints_its_chosen_fits_flags(tmp_path, capsys):
    # two candidates, the one with the narrow bounds chosen by name
    study = _study(tmp_path, 'choose = "tanh"').read_text().replace('model = "mr_tanh"\n', "")
    candidates = (
        f'[[candidates]]\nname = "tanh"\nmodel = "mr_tanh"\n{NARROW}\n\n'
        '[[candidates]]\nname = "tanh_wide"\nmodel = "mr_tanh"\n\n[[records]]'
    )
    choice = tmp_path / "choice.toml"
    choice.write_text(study.replace("[[records]]", candidates, 1))
    assert main(["identify", str(choice), "--json", "--out", str(tmp_path / "out")]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["kind"] == "model_choice" and js["chosen"] == "tanh"
    assert sorted(js["at_bound"]) == ["beta", "c_0"]
    assert js["fit_status"].startswith("converged, 2 parameters at a bound")


def test_without_narrow_bounds_nothing_is_at_a_bound_and_the_text_output_lists_flags(
    tmp_path, capsys
):
    study = _study(tmp_path)
    assert main(["identify", str(study), "--out", str(tmp_path / "out")]) == 0
    printed = capsys.readouterr().out
    js = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert js["at_bound"] == []
    # k, f0 and delta are 0 in the records' force law: their estimates sit within their
    # standard errors of 0
    assert {"k", "f0", "delta"} <= set(js["poorly_determined"])
    assert js["fit_status"] == f"converged, {len(js['poorly_determined'])} poorly determined"
    assert "fit status: converged," in printed and "poorly determined (standard error" in printed


def test_a_huge_standard_error_is_flagged_and_a_missing_one_is_not(tmp_path):
    result = fit_records(load_study(_study(tmp_path)), **QUIET)
    assert "c_0" not in result.poorly_determined and "alpha_0" not in result.poorly_determined
    se = dict(result.standard_errors)
    se["c_0"] = 1e3 * abs(result.parameters["c_0"])  # huge
    se["alpha_0"] = math.nan  # not a standard error: not counted
    se["k"] = None
    flagged = dataclasses.replace(result, standard_errors=se)
    assert "c_0" in flagged.poorly_determined
    assert "alpha_0" not in flagged.poorly_determined and "k" not in flagged.poorly_determined
    assert "c_0" in flagged.to_json()["poorly_determined"]
    assert any(
        line.startswith("poorly determined") and "c_0" in line for line in flagged.flag_lines()
    )
    # fixed parameters are never flagged, whatever their value and bounds
    fixed = dataclasses.replace(result, fixed=("c_0",), bounds={"c_0": (900.0, 2000.0)})
    assert "c_0" not in fixed.at_bound and "c_0" not in fixed.poorly_determined


def test_a_parameter_without_effect_has_an_infinite_standard_error_and_is_flagged(tmp_path):
    # the only fit record is at 0 A: the current laws' slopes c_1 and alpha_1 multiply
    # i = 0, so their Jacobian columns are exactly zero and the records say nothing of
    # them (the pseudo-inverse of JᵀJ used to report a standard error of 0 for both)
    result = fit_records(load_study(_study(tmp_path)), **QUIET)
    assert math.isinf(result.standard_errors["c_1"])
    assert math.isinf(result.standard_errors["alpha_1"])
    assert {"c_1", "alpha_1"} <= set(result.poorly_determined)
    assert math.isfinite(result.standard_errors["c_0"]) and result.standard_errors["c_0"] > 0
    js = result.to_json()
    assert js["standard_errors"]["c_1"] is None or math.isinf(js["standard_errors"]["c_1"])
    assert "c_1" in js["poorly_determined"]
    # an independent case: one column of zeros and two equal columns
    jac = np.column_stack([np.ones(50), np.zeros(50), np.arange(50.0), np.arange(50.0)])
    assert undetermined(jac).tolist() == [False, True, True, True]
    assert not undetermined(np.column_stack([np.ones(50), np.arange(50.0)])).any()


def test_x0_and_its_default_bound_are_in_the_bounds_report(tmp_path):
    # a Bouc-Wen fit of a few iterations: its result reports x0's default +-0.05 m
    path = _study(tmp_path, "max_iter = 3\nscreen_iter = 1", model="bouc_wen_modified")
    result = fit_records(load_study(path), **QUIET)
    assert result.bounds["x0"] == (-0.05, 0.05)
    assert result.units["x0"] == "m"
    assert "k0" not in result.bounds and "A" not in result.bounds  # fixed by default
    result.write(tmp_path / "out")
    report = (tmp_path / "out" / "report.md").read_text()
    row = next(line for line in report.splitlines() if line.startswith("| x0 |"))
    assert "| -0.05 | 0.05 |" in row


# -- the reference --------------------------------------------------------------------------
def test_a_study_without_a_reference_has_no_reference_nrmse_or_curve(tmp_path):
    result = fit_records(load_study(_study(tmp_path)), **QUIET)
    assert result.reference is None
    assert result.reference_mean_nrmse() is None
    assert result.reference_mean_nrmse_same_input() is None
    for rec in result.records:
        assert rec.nrmse_reference is None and rec.reference is None  # no curve to draw
    result.write(tmp_path / "out")
    report = (tmp_path / "out" / "report.md").read_text()
    assert "published fit" not in report
    assert "reference: none" in report
    js = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert js["reference"] is None and js["reference_mean_nrmse"] is None
    assert js["spec"]["study"]["options"]["reference"] is None


@pytest.mark.parametrize(
    ("value", "expected"), [('"utfsm"', "utfsm"), ("true", "utfsm"), ("false", None)]
)
def test_the_reference_key_names_a_reference(tmp_path, value, expected):
    assert load_study(_study(tmp_path, f"reference = {value}")).options.reference == expected


@pytest.mark.parametrize(
    ("value", "message"),
    [('"spencer"', "key 'reference'.*unknown reference 'spencer'"), ("3", "key 'reference'")],
)
def test_an_unknown_reference_is_refused_by_key(tmp_path, value, message):
    with pytest.raises(InputError, match=message) as info:
        load_study(_study(tmp_path, f"reference = {value}"))
    assert "flags.toml" in str(info.value)


def test_a_named_reference_is_drawn_and_reported(tmp_path):
    result = fit_records(load_study(_study(tmp_path, 'reference = "utfsm"')), **QUIET)
    assert result.reference["key"] == "utfsm"
    assert "DanielMaurelE/vRTHS_AMBC_MRdamper" in result.reference["source"]
    assert all(rec.reference is not None for rec in result.records)
    assert result.reference_mean_nrmse() is not None
    result.write(tmp_path / "out")
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| record | role | current [A] | NRMSE | published fit |" in report


SHIPPED = sorted(
    p for p in (REPO / "identification").glob("utfsm_*.toml") if "model_choice" not in p.name
)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_the_shipped_utfsm_studies_name_the_utfsm_reference(path):
    assert load_study(path, data_root=REPO).options.reference == "utfsm"


def test_the_shipped_reference_nrmse_is_unchanged(shared_data):
    # a few iterations of the tanh study on the 2 mm / 5 Hz records: the published fit's
    # NRMSE per record is the one simulated apart, on the records as given (v column) and
    # on the study's own central-difference velocity
    study = load_study(
        REPO / "identification" / "utfsm_mr_tanh.toml", data_root=shared_data / "mr_damper_utfsm"
    )
    chosen = tuple(r for r in study.records if r.file.startswith("2mm5Hz"))
    options = dataclasses.replace(study.options, starts=1, max_iter=2, screen_iter=1)
    study = dataclasses.replace(study, records=chosen, options=options)
    records = load_records(study)
    result = fit_records(study, records, **QUIET)
    el = BoucWenDamper()
    p = el.parameter_vector()
    given = [dataclasses.replace(r, v=r.v_column) for r in records]
    for recs, attr in ((given, "nrmse_reference"), (records, "nrmse_reference_same_input")):
        forces = simulate_force(el, p, recs, [record_substeps(el, r) for r in recs])
        for rec, fit, f in zip(recs, result.records, forces, strict=True):
            assert getattr(fit, attr) == pytest.approx(nrmse(f, rec.force), rel=1e-9)
    # the values of the same run before the reference became a name (boolean key, default on)
    assert result.reference_mean_nrmse() == pytest.approx(0.127584104994366, rel=1e-12)
    assert result.reference_mean_nrmse_same_input() == pytest.approx(0.11216275136281469, rel=1e-12)
    assert result.reference["name"] == "published UTFSM fit (docs/science.md §5), SI"


def test_a_voltage_driven_study_is_refused_the_current_driven_reference(tmp_path):
    study = _study(tmp_path, 'reference = "utfsm"\n[model_options]\ninput = "voltage"')
    with pytest.raises(InputError, match=r"'utfsm' is a current-driven damper"):
        fit_records(load_study(study), **QUIET)
    # without a reference the voltage-driven fit runs, its laws per volt
    plain = _study(tmp_path, '[model_options]\ninput = "voltage"')
    result = fit_records(load_study(plain), **QUIET)
    assert result.converged and result.units["c_1"] == "N s/(m V)"
    assert result.reference is None


def test_an_unknown_command_kind_is_refused_by_key_with_exit_2(tmp_path, capsys):
    study = _study(tmp_path, '[model_options]\ninput = "volts"')
    out = tmp_path / "out"
    assert main(["identify", str(study), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "model_options.input = 'volts'; expected one of ['current', 'voltage']" in err
    assert str(study) in err and "Traceback" not in err
    assert not (out / "fitted_parameters.json").exists()  # refused before any fit
