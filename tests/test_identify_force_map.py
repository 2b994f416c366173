"""Force-map identification of the muscle law (workbench.identify.force_map)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from workbench.actuators.muscle import DEFAULT_LAW_FILE, MuscleForceLaw
from workbench.errors import InputError
from workbench.identify.force_map import install_fit, load_force_map, run_study

MUSCLE_DIR = "fluidic_muscle_dmsp"
DMSP20 = "DMSP-20-300_MartensBoblan2017_A1.csv"
DMSP10 = "DMSP-10-250_MartensBoblan2017_A2.csv"


def _study(tmp: Path, body: str, name: str = "study.toml") -> Path:
    path = tmp / name
    path.write_text(body)
    return path


def _measured(path: Path, rest_length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Independent reader: (pressure Pa, contraction, force N) of the non-zero points."""
    df = pd.read_csv(path, comment="#")
    lengths = np.array([float(c.split("=")[1].rstrip("m")) for c in df.columns[1:]])
    grid = df.iloc[:, 1:].to_numpy()
    i, j = np.nonzero(grid > 0)
    return df.iloc[:, 0].to_numpy()[i], 1 - lengths[j] / rest_length, grid[i, j]


@pytest.fixture(scope="module")
def result(repo, shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("dmsp20")
    messages: list[str] = []
    res = run_study(
        repo / "identification" / "dmsp20_muscle.toml",
        data_root=shared_data / MUSCLE_DIR,
        out=out,
        progress=messages.append,
    )
    return res, out, messages


def test_dmsp20_fit_converges_within_five_percent(result, shared_data):
    res, _, messages = result
    assert res.converged and res.status == "Solve_Succeeded"
    assert res.model == "tondu_lopez"
    p, eps, F = _measured(shared_data / MUSCLE_DIR / DMSP20, 0.300)
    assert len(res.points) == F.size == 60  # the zeros are missing points, not fitted
    # NRMSE recomputed from the measured file with an independent form of the law.
    c = res.parameters
    raw = math.pi * 0.010**2 * p * (c["a"] * (1 - eps) ** 2 - c["b"]) - c["f0"]
    raw -= c["fe"] * (1 - np.exp(-eps / c["eps_e"]))
    model = np.maximum(raw, 0)
    nrmse = np.linalg.norm(model - F) / np.linalg.norm(F - F.mean())  # docs/science.md §5
    assert nrmse == pytest.approx(res.nrmse, rel=1e-9)
    assert nrmse <= 0.05
    assert res.rmse == pytest.approx(np.sqrt(np.mean((model - F) ** 2)), rel=1e-9)
    assert any("NRMSE" in m for m in messages)


def test_dmsp20_coefficients_are_determined(result):
    res, _, _ = result
    se = dict(zip(res.names, res.std_errors, strict=True))
    # The braid factors are sharp; the threshold terms trade off (reported, not hidden).
    assert se["a"] < 0.02 * res.parameters["a"]
    assert se["b"] < 0.02 * res.parameters["b"]
    assert all(np.isfinite(res.std_errors)) and all(s > 0 for s in res.std_errors)
    # The convex starting fit (cvxpy, eps_e on a grid) is close to Ipopt's optimum.
    assert res.initial[0] == pytest.approx(res.values[0], rel=0.05)
    assert res.parameters["eps_e"] < 0.06  # the threshold is reached by the 2nd length


def test_dmsp20_summary_files_and_schema(result):
    res, out, _ = result
    for name in ("summary.json", "parameters.csv", "points.csv", "report.md"):
        assert (out / name).is_file()
    for fig in ("force_map.png", "pair_frequency_response.png"):
        assert (out / fig).stat().st_size > 10_000
    js = json.loads((out / "summary.json").read_text())
    assert js["model"] == "tondu_lopez" and js["status"] == "Solve_Succeeded"
    assert set(js["parameters"]) == {"a", "b", "f0", "fe", "eps_e"}
    assert js["records"] == [
        {
            "file": DMSP20,
            "role": "fit",
            "nrmse": res.nrmse,
            "rmse": res.rmse,
            "max_error": res.max_error,
            "points": 60,
        }
    ]
    points = pd.read_csv(out / "points.csv")
    assert points["residual_N"].to_numpy() == pytest.approx(
        (points["model_N"] - points["measured_N"]).to_numpy()
    )
    assert len(js["holdout"]) == 5  # the five lengths with measured forces


def test_pair_frequency_response_bandwidth(result):
    res, _, _ = result
    tau = res.pair["tau"]
    assert tau == 0.030
    # First-order lag: half-power bandwidth 1/(2πτ) = 5.305 Hz (docs/science.md §4, Fig. 6).
    assert res.pair["bandwidth_hz"] == pytest.approx(1 / (2 * math.pi * tau), rel=1e-4)
    f = res.frequency["f_hz"]
    gain = res.frequency["gain"]
    expected = res.pair["dc_gain"] / np.sqrt(1 + (2 * np.pi * f * tau) ** 2)
    assert gain == pytest.approx(expected, rel=1e-9)


def test_install_fit_round_trip(result, tmp_path, shared_data):
    res, _, _ = result
    target = install_fit(res, tmp_path)
    assert target == tmp_path / "dmsp20_muscle.json"
    law = MuscleForceLaw.from_json(target)
    body = json.loads(target.read_text())
    assert body["provenance"]["study"] == "dmsp20_muscle.toml"
    assert body["provenance"]["data_files"] == [DMSP20]
    assert body["units"]["f0"] == "N" and body["rest_length"] == 0.3
    p, eps, _ = _measured(shared_data / MUSCLE_DIR / DMSP20, 0.300)
    assert law.evaluate(p, eps) == pytest.approx(res.law.evaluate(p, eps), rel=1e-12)
    # The shipped file is this fit.
    shipped = MuscleForceLaw.from_json(DEFAULT_LAW_FILE)
    assert shipped.theta == pytest.approx(res.law.theta, rel=1e-6)


def test_polynomial_model_and_second_muscle(repo, shared_data, tmp_path):
    root = shared_data / MUSCLE_DIR
    poly = _study(
        tmp_path,
        f'kind = "force_map"\nmodel = "polynomial"\nfile = "{DMSP20}"\nrest_length = 0.300\n',
        "poly.toml",
    )
    res = run_study(poly, data_root=root)
    assert res.converged and res.nrmse <= 0.05
    # Linear in its coefficients: Ipopt lands on the ordinary least-squares solution.
    p, eps, F = _measured(root / DMSP20, 0.300)
    X = np.column_stack([p, p * eps, np.ones_like(eps), eps, eps**2, eps**3])
    assert np.array(res.values) == pytest.approx(np.linalg.lstsq(X, F, rcond=None)[0], rel=1e-6)
    # The same Tondu–Lopez form on the DMSP-10-250 map (r0 = 5 mm, L0 = 0.250 m), and the
    # shared data root itself may be given as data_root.
    ten = _study(
        tmp_path,
        'kind = "force_map"\nmodel = "tondu_lopez"\n'
        f'data_root = "../shared/data/{MUSCLE_DIR}"\nfile = "{DMSP10}"\n'
        "rest_length = 0.250\ninner_radius = 0.005\n[pair]\ntau = 0.02\nstroke = 0.015\n",
        "dmsp10.toml",
    )
    res10 = run_study(ten, data_root=shared_data)
    assert res10.converged and res10.nrmse <= 0.05
    assert len(res10.points) == 40
    assert res10.pair["bandwidth_hz"] == pytest.approx(1 / (2 * math.pi * 0.02), rel=1e-4)


# -- refused inputs ---------------------------------------------------------------------------
GOOD = (
    'kind = "force_map"\nmodel = "tondu_lopez"\nfile = "map.csv"\n'
    "rest_length = 0.300\ninner_radius = 0.010\n"
)
HEADER = "# test map\npressure_Pa,F_N_at_L=0.296m,F_N_at_L=0.282m\n"


@pytest.mark.parametrize(
    ("study", "csv", "message"),
    [
        (GOOD.replace('"map.csv"', '"absent.csv"'), None, r"key 'file'.*not found"),
        (GOOD.replace("tondu_lopez", "mckibben"), None, r"key 'model' = 'mckibben'"),
        (GOOD + "rest_lenght = 0.3\n", None, r"unknown key\(s\) \['rest_lenght'\]"),
        (GOOD + "[pair]\nbias = 3e5\n", None, r"unknown key\(s\) \['pair.bias'\]"),
        (GOOD.replace("force_map", "records"), None, r"key 'kind'"),
        (GOOD.replace("inner_radius = 0.010\n", ""), None, r"missing key 'inner_radius'"),
        (GOOD.replace("0.300", "-0.3"), None, r"key 'rest_length' = -0.3"),
        (GOOD + "[pair]\nbias_pressure = 4e5\n", None, r"pair.bias_pressure"),
        (GOOD, "pressure,F1,F2\n1,2,3\n", r"line 1: header must start with 'pressure_Pa'"),
        (GOOD, "pressure_Pa,F_N_at_L=0.296m,force\n", r"line 1: column 'force'"),
        (GOOD, HEADER + "1e5,200,100\n2e5,300\n", r"line 4: 2 values, expected 3"),
        (GOOD, HEADER + "1e5,200,abc\n", r"line 3: a value is not a number"),
        (GOOD, HEADER + "1e5,200,-4\n", r"line 3: negative"),
        (GOOD, HEADER + "1e5,0,0\n2e5,0,0\n", r"no measured point"),
    ],
)
def test_refused_inputs_name_file_and_key(tmp_path, study, csv, message):
    path = _study(tmp_path, study)
    if csv is not None:
        (tmp_path / "map.csv").write_text(csv)
    with pytest.raises(InputError, match=message) as err:
        run_study(path, data_root=tmp_path)
    named = "map.csv" if csv is not None else "study.toml"
    assert named in str(err.value)


def test_missing_study_file(tmp_path):
    with pytest.raises(InputError, match=r"study file .*nope\.toml does not exist"):
        run_study(tmp_path / "nope.toml")


def test_stroke_beyond_the_fitted_range_is_refused(shared_data, tmp_path):
    # ±50 mm on a 300 mm muscle leaves the measured contraction range (0.013–0.21).
    study = _study(
        tmp_path,
        GOOD.replace("map.csv", DMSP20) + "[pair]\nstroke = 0.05\n",
    )
    with pytest.raises(InputError, match=r"study.toml: table 'pair': stroke"):
        run_study(study, data_root=shared_data / MUSCLE_DIR)


def test_too_few_points_for_the_law(tmp_path):
    (tmp_path / "map.csv").write_text(HEADER + "1e5,200,100\n2e5,300,0\n")
    with pytest.raises(InputError, match="3 measured points cannot determine 5"):
        run_study(_study(tmp_path, GOOD), data_root=tmp_path)


def test_loader_keeps_grid_and_drops_zeros(shared_data):
    m = load_force_map(shared_data / MUSCLE_DIR / DMSP20)
    assert m.pressures.size == 21 and m.lengths.size == 6  # README: 21 pressures × 6 lengths
    assert m.pressures.min() == 35e3 and m.pressures.max() == 675e3
    assert np.all(m.force > 0) and m.n == 60
    assert 0.222 not in set(m.length)  # that column holds no force at all
