"""Tests of workbench.identify.model_choice: several candidates fitted to the same
records, the table (counts, RSS, AIC, BIC checked against an independent calculation),
the choice (the model that made the data wins the BIC, in both directions: a needed
parameter is kept, an unneeded one is not), results, installation, the CLI and
refused input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.errors import InputError
from workbench.identify import identify_study, install_fit
from workbench.identify.model_choice import (
    ModelChoiceResult,
    information_criteria,
    load_choice_study,
    run_choice_study,
)

FS = 200.0  # Hz
N_SAMPLES = 300
NOISE = 5.0  # N
# (file, current A, role, amplitude mm, frequency Hz)
RECORDS = [
    ("a.txt", 0.0, "fit", 3.0, 2.0),
    ("b.txt", 0.5, "fit", 5.0, 1.5),
    ("c.txt", 1.0, "fit", 2.0, 3.0),
    ("d.txt", 0.75, "validate", 4.0, 2.5),
]
# (name, fixed parameters): k = 8, 7 and 6 free parameters of mr_tanh
CANDIDATES = [
    ("tanh", {}),
    ("tanh_no_delta", {"delta": 0.0}),
    ("tanh_no_delta_f0", {"delta": 0.0, "f0": 0.0}),
]


def _tanh_law(p: dict[str, float], x: np.ndarray, v: np.ndarray, i: float) -> np.ndarray:
    """F = c(i) v + k x + f0 + α(i) tanh(β v + δ x), typed independently of the model."""
    c = p["c_0"] + p["c_1"] * i
    alpha = p["alpha_0"] + p["alpha_1"] * i
    return c * v + p["k"] * x + p["f0"] + alpha * np.tanh(p["beta"] * v + p["delta"] * x)


def _write_study(folder: Path, delta: float, extra: str = "") -> Path:
    truth = {
        "c_0": 900.0,
        "c_1": 1500.0,
        "k": 1200.0,
        "f0": 12.0,
        "alpha_0": 150.0,
        "alpha_1": 600.0,
        "beta": 150.0,
        "delta": delta,
    }
    data = folder / "data"
    data.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(11)
    t = np.arange(N_SAMPLES) / FS
    for file, current, _, amp, freq in RECORDS:
        x = amp * 1e-3 * np.sin(2 * np.pi * freq * t)
        v = amp * 1e-3 * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t)
        f = _tanh_law(truth, x, v, current) + NOISE * rng.standard_normal(t.size)
        np.savetxt(data / file, np.column_stack([t, x * 1e3, v * 1e3, f]))
    lines = [
        'data_root = "data"',
        'columns = ["t", "x", "v", "F"]',
        'units = { x = "mm", v = "mm/s", F = "N" }',
        "starts = 1",
        "reference = false",
        "threads = 1",
        extra,
    ]
    for name, fixed in CANDIDATES:
        lines += ["[[candidates]]", f'name = "{name}"', 'model = "mr_tanh"']
        if fixed:
            lines.append("fixed = { " + ", ".join(f"{k} = {v}" for k, v in fixed.items()) + " }")
    for file, current, role, _, _ in RECORDS:
        lines += ["[[records]]", f'file = "{file}"', f"current = {current}", f'role = "{role}"']
    path = folder / "choice.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _independent_scores(result: ModelChoiceResult) -> dict[str, tuple[int, int, float]]:
    """k, N, RSS from the modelled and measured forces of each candidate's result."""
    out = {}
    for score, res in zip(result.scores, result.results, strict=True):
        k = sum(1 for n in res.parameters if n not in res.fixed)
        fits = [r for r in res.records if r.role == "fit"]
        n = sum(r.force.size for r in fits)  # no warm-up: every sample counts
        rss = sum(
            float(np.sum((r.model - r.force) ** 2) / np.sum((r.force - r.force.mean()) ** 2))
            for r in fits
        )
        out[score.name] = (k, n, rss)
    return out


@pytest.fixture(scope="module")
def needed(tmp_path_factory):
    """Data with δ = 15 1/m: the stroke term inside the tanh is needed."""
    folder = tmp_path_factory.mktemp("needed")
    return run_choice_study(_write_study(folder, delta=15.0)), folder


def test_table_counts_and_criteria_against_an_independent_calculation(needed):
    result, _ = needed
    assert [s.name for s in result.scores] == [c[0] for c in CANDIDATES]
    ref = _independent_scores(result)
    for s in result.scores:
        k, n, rss = ref[s.name]
        assert (s.k, s.n) == (k, n)
        assert s.n == 3 * N_SAMPLES
        assert s.rss == pytest.approx(rss, rel=1e-10)
        # AIC = N ln(RSS/N) + 2k, BIC = N ln(RSS/N) + k ln N, typed again here
        assert s.aic == pytest.approx(n * math.log(rss / n) + 2 * k, rel=1e-12)
        assert s.bic == pytest.approx(n * math.log(rss / n) + k * math.log(n), rel=1e-12)
    for s, res in zip(result.scores, result.results, strict=True):
        (val,) = [r for r in res.records if r.role == "validate"]
        e = np.linalg.norm(val.model - val.force) / np.linalg.norm(val.force - val.force.mean())
        assert s.validate_nrmse == pytest.approx(e, rel=1e-10)
    assert [s.k for s in result.scores] == [8, 7, 6]
    assert min(s.delta_bic for s in result.scores) == 0.0
    assert information_criteria(2.0, 100, 3) == pytest.approx(
        (100 * math.log(0.02) + 6, 100 * math.log(0.02) + 3 * math.log(100))
    )


def test_a_needed_parameter_wins_the_bic(needed):
    result, _ = needed
    assert result.chosen == "tanh"
    assert result.converged
    by = {s.name: s for s in result.scores}
    # the true model fits to the noise floor, on the validation record too
    assert by["tanh"].validate_nrmse < by["tanh_no_delta"].validate_nrmse
    assert by["tanh_no_delta"].bic - by["tanh"].bic > 10


def test_an_unneeded_parameter_loses_the_bic_and_a_name_overrides(tmp_path, capsys):
    # δ = 0 in the data: the 8-parameter model fits a little better (it always can),
    # but not by the BIC's ln N ≈ 6.8 per parameter; f0 = 12 N is needed
    result = run_choice_study(_write_study(tmp_path / "b", delta=0.0))
    by = {s.name: s for s in result.scores}
    assert by["tanh"].rss <= by["tanh_no_delta"].rss
    assert result.chosen == "tanh_no_delta"
    assert by["tanh_no_delta_f0"].bic > by["tanh_no_delta"].bic
    # a name overrides the criterion; through the CLI: one JSON object, exit 0
    study = _write_study(tmp_path / "c", delta=0.0, extra='choose = "tanh"')
    assert main(["identify", str(study), "--out", str(tmp_path / "cli"), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["chosen"] == "tanh" and obj["criterion"] == "tanh"
    assert [row["name"] for row in obj["table"]] == [c[0] for c in CANDIDATES]
    assert [row["bic"] for row in obj["table"]] == pytest.approx([s.bic for s in result.scores])


def test_results_written_and_installed(needed, tmp_path):
    result, _ = needed
    out = result.write(tmp_path / "out")
    for name in ("model_choice.csv", "summary.json", "report.md"):
        assert (out / name).is_file(), name
    for cand, _ in CANDIDATES:
        assert (out / cand / "summary.json").is_file()
    table = (out / "model_choice.csv").read_text().splitlines()
    assert len(table) == 1 + len(CANDIDATES)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["chosen"] == "tanh" and summary["kind"] == "model_choice"
    assert "| tanh (chosen) |" in (out / "report.md").read_text()
    path = install_fit(result, tmp_path / "data")
    assert path == tmp_path / "data" / "actuators" / "choice.json"
    installed = json.loads(path.read_text())
    assert installed["model"] == "mr_tanh"
    assert installed["parameters"] == pytest.approx(result.results[0].parameters)
    assert installed["model_choice"]["chosen"] == "tanh"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ('model = "mr_tanh"\n', "key 'model': a model-choice study names its models"),
        ('models = ["mr_tanh", "bouc_wen_modified"]\n', "'models' and 'candidates' are both"),
        ("fixed = { f0 = 0.0 }\n", "at the top level.*per candidate"),
        ('choose = "best"\n', "key 'choose': 'best'"),
        ('install_as = "../x"\n', "key 'install_as'"),
    ],
)
def test_refused_study_keys(tmp_path, change, message):
    path = _write_study(tmp_path, delta=0.0)
    path.write_text(change + path.read_text())
    with pytest.raises(InputError, match=message) as info:
        load_choice_study(path)
    assert "choice.toml" in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('name = "tanh_no_delta"', 'name = "tanh"', "candidate name 'tanh' is given twice"),
        (
            "fixed = { delta = 0.0 }",
            "fixed = { gamma = 0.0 }",
            "candidate 'tanh_no_delta'.*fixed.gamma",
        ),
        ('model = "mr_tanh"', 'model = "magic"', "candidate 'tanh'.*unknown model 'magic'"),
        ('name = "tanh_no_delta"', 'name = "no delta"', "candidate name 'no delta'"),
        ('name = "tanh_no_delta"', 'nom = "x"', "candidates\\[1\\].*unknown key"),
    ],
)
def test_refused_candidates(tmp_path, old, new, message):
    path = _write_study(tmp_path, delta=0.0)
    path.write_text(path.read_text().replace(old, new, 1))
    with pytest.raises(InputError, match=message) as info:
        load_choice_study(path)
    assert "choice.toml" in str(info.value)


def test_one_candidate_and_a_missing_record_are_refused(tmp_path):
    path = _write_study(tmp_path, delta=0.0)
    text = path.read_text()
    one = text.split("[[candidates]]")
    (tmp_path / "one.toml").write_text(
        one[0] + "[[candidates]]" + one[1] + text[text.index("[[records]]") :]
    )
    with pytest.raises(InputError, match="at least 2 candidates"):
        load_choice_study(tmp_path / "one.toml")
    (tmp_path / "data" / "a.txt").unlink()
    with pytest.raises(InputError, match="record file not found.*a.txt"):
        identify_study(path, out=tmp_path / "o", progress=lambda m: None)
