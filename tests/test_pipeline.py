"""`workbench run --refit`: a fresh identification used for one run only (issue 5, item 5)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.pipeline import refit_elements
from workbench.studies import load_design

ACTIVE_ONLY = """
name = "refit_active"
axis = "x"

[body]
preset = "seated_x_3dof"
occupant_mass = 90.0

[suspension]
cs = 15000.0
ds = 1000.0
travel_limit = 0.025

[excitation]
spectrum = "{repo}/data/spectra/AT1x.csv"
rms = 0.2582
duration = 20.0
fs = 500.0
seed = 1
transient = 5.0

[active]
element = "{repo}/data/actuators/dmsp20_muscle.json"
bias_pressure = 300e3
max_pressure = 600e3
tau = 0.03
"""


@pytest.fixture()
def active_design(tmp_path: Path, repo: Path) -> Path:
    path = tmp_path / "refit_active.toml"
    path.write_text(ACTIVE_ONLY.format(repo=repo))
    return path


def test_refit_reproduces_the_installed_fit(
    active_design: Path, tmp_path: Path, repo: Path, shared_data: Path
) -> None:
    """Refitting the muscle from the DMSP-20 map gives back the shipped fit (same study,
    same seed), written under the run's folder and read instead of data/actuators."""
    design = load_design(active_design)
    shipped = repo / "data" / "actuators" / "dmsp20_muscle.json"
    before = shipped.read_bytes()
    folder = refit_elements(design, tmp_path / "out")
    assert folder == tmp_path / "out" / "refit" / "actuators"
    fresh = json.loads((folder / "dmsp20_muscle.json").read_text())
    ref = json.loads(before)
    assert fresh["parameters"].keys() == ref["parameters"].keys()
    for name, value in ref["parameters"].items():
        assert fresh["parameters"][name] == pytest.approx(value, rel=1e-4, abs=1e-9), name
    assert shipped.read_bytes() == before  # no tracked file changed
    refitted = load_design(active_design, folder)
    assert Path(refitted.systems["active"].source).parent == folder
    assert refitted.element_dir == folder
    assert refitted.digest() != design.digest()
    # the same element (same law, same numbers) gives the same passive-relative behaviour
    a = design.systems["active"].element.parameter_vector()
    b = refitted.systems["active"].element.parameter_vector()
    np.testing.assert_allclose(b, a, rtol=1e-4)


def test_refit_without_the_measured_data_is_refused(active_design: Path, tmp_path: Path) -> None:
    empty = tmp_path / "nodata"
    empty.mkdir()
    with pytest.raises(InputError, match="--refit needs the measured data"):
        refit_elements(load_design(active_design), tmp_path / "out", data_root=empty)


def test_refit_of_an_element_without_a_source_study(
    active_design: Path, tmp_path: Path, repo: Path
) -> None:
    element = tmp_path / "anonymous.json"
    data = json.loads((repo / "data" / "actuators" / "dmsp20_muscle.json").read_text())
    data.pop("provenance")
    element.write_text(json.dumps(data))
    text = active_design.read_text().replace(
        f"{repo}/data/actuators/dmsp20_muscle.json", str(element)
    )
    active_design.write_text(text)
    with pytest.raises(InputError, match="names no source_study"):
        refit_elements(load_design(active_design), tmp_path / "out")


def test_load_design_refuses_a_missing_element_folder(active_design: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="element folder"):
        load_design(active_design, tmp_path / "missing")


def test_cli_data_root_needs_refit(active_design: Path, tmp_path: Path) -> None:
    from workbench.cli import main

    code = main(["run", str(active_design), "--data-root", str(tmp_path), "--out", str(tmp_path)])
    assert code == 2


def test_load_design_without_the_file_in_the_folder_keeps_the_design_file(
    active_design: Path, tmp_path: Path, repo: Path
) -> None:
    folder = tmp_path / "other"
    folder.mkdir()
    shutil.copy(repo / "data" / "actuators" / "utfsm_mr_tanh.json", folder)
    design = load_design(active_design, folder)
    assert design.systems["active"].source == f"{repo}/data/actuators/dmsp20_muscle.json"


def test_a_stored_front_that_is_not_json_is_traced_again(
    active_design: Path, tmp_path: Path
) -> None:
    """A truncated pareto_active.json (a killed run) is traced afresh, without a traceback."""
    from workbench.pipeline import stored_or_traced_fronts

    text = active_design.read_text() + (
        "\n[pareto]\nk1 = [-1000000.0, 50000.0]\nk2 = [-100000.0, 10000.0]\npoints = 2\n"
        "starts = 1\nspread_seeds = 1\n"
    )
    active_design.write_text(text.replace("duration = 20.0", "duration = 12.0"))
    design = load_design(active_design)
    out = tmp_path / "out"
    out.mkdir()
    (out / "pareto_active.json").write_text('{"system": "active", "points": [')
    fronts = stored_or_traced_fronts(design, out)
    stored = json.loads((out / "pareto_active.json").read_text())  # written anew, whole
    assert stored["study"]["digest"] == design.digest()
    assert [p["point"] for p in fronts["active"]["points"]] == [1, 2]
    assert fronts["active"]["points"] == stored["points"]


def test_a_worker_that_dies_is_a_solver_error_naming_the_front(
    active_design: Path, tmp_path: Path
) -> None:
    """A front's worker killed mid-trace (SIGKILL): SolverError (exit 1), not a traceback."""
    import multiprocessing
    import os
    import signal
    import threading
    import time

    from workbench.errors import SolverError
    from workbench.pipeline import trace_fronts

    design = load_design(active_design)

    def kill_the_worker() -> None:
        for _ in range(600):
            children = multiprocessing.active_children()
            if children:
                time.sleep(0.5)
                os.kill(children[0].pid, signal.SIGKILL)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_the_worker)
    killer.start()
    with pytest.raises(SolverError, match="the active front died") as err:
        trace_fronts(design, ["active"], tmp_path, workers=2)
    killer.join()
    assert "none" in str(err.value) and not (tmp_path / "pareto_active.json").exists()


def _without_seconds(obj):
    if isinstance(obj, dict):
        return {k: _without_seconds(v) for k, v in obj.items() if k != "seconds"}
    if isinstance(obj, list):
        return [_without_seconds(v) for v in obj]
    return obj


def test_run_writes_each_fronts_points_and_resumes_from_them(
    active_design: Path, tmp_path: Path
) -> None:
    """`run` writes points_<system>.jsonl as points finish; `run --resume` goes on after
    them to the same front; a points file of other settings is traced afresh."""
    from workbench.pipeline import trace_fronts

    text = active_design.read_text() + (
        "\n[pareto]\nk1 = [-1000000.0, 50000.0]\nk2 = [-100000.0, 10000.0]\npoints = 3\n"
        "starts = 1\nspread_seeds = 1\n"
    )
    active_design.write_text(text.replace("duration = 20.0", "duration = 9.0"))
    design = load_design(active_design)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    whole.mkdir()
    cut.mkdir()
    uninterrupted = trace_fronts(design, ["active"], whole, workers=1)["active"]
    lines = (whole / "points_active.jsonl").read_text().splitlines()
    assert [json.loads(t)["point"]["point"] for t in lines[1:]] == [1, 3, 2]
    (cut / "points_active.jsonl").write_text("\n".join(lines[:3]) + "\n")  # killed at No. 2
    resumed = trace_fronts(design, ["active"], cut, workers=1, resume=True)["active"]
    assert _without_seconds(resumed) == _without_seconds(uninterrupted)
    header = json.loads(lines[0]) | {"fingerprint": "another trace's"}
    (cut / "points_active.jsonl").write_text(json.dumps(header) + "\n" + lines[1] + "\n")
    again = trace_fronts(design, ["active"], cut, workers=1, resume=True)["active"]
    assert _without_seconds(again) == _without_seconds(uninterrupted)
