"""Design sweeps: expansion, job keys, the result store, and the three executors.

The sweeps here are evaluate jobs on the full AT1x record (about a second each), so
that the 90 kg passive row can be held to the paper's Table 1.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from workbench.body import seated_x_3dof
from workbench.errors import InputError
from workbench.studies import load_design
from workbench.sweep import (
    load_sweep,
    run_job,
    run_sweep,
    toml_dumps,
)

REPO = Path(__file__).resolve().parents[1]
AT1X = REPO / "designs" / "seat_x_AT1x.toml"
GAINS = (-5000.0, -2000.0)  # N/m, N s/m: a stable active pair (skyhook plus stiffness)


def _sweep_file(folder: Path, name: str, text: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\ndesign = "{AT1X}"\n' + text)
    return path


SMALL = """
job = "evaluate"
systems = ["passive", "active"]
gains = [[-5000.0, -2000.0]]
[vary]
"body.occupant_mass" = [55.0, 90.0]
"""


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The 2 masses × 2 systems evaluate sweep, run on the local executor (2 workers)."""
    folder = tmp_path_factory.mktemp("small")
    sweep = load_sweep(_sweep_file(folder, "small", SMALL))
    result = run_sweep(sweep, out=folder / "local", executor="local", workers=2)
    return sweep, result


# -- the sweep file and its jobs -------------------------------------------------------------
def test_toml_writer_reads_back_every_shipped_design_and_odd_values():
    for path in sorted((REPO / "designs").glob("*.toml")):
        doc = tomllib.loads(path.read_text())
        assert tomllib.loads(toml_dumps(doc)) == doc, path.name
    odd = {
        "a": 'quote " backslash \\ tab \t del \x7f é',
        "big": 1e300,
        "tiny": 5e-324,
        "neg": -0.0,
        "inf": float("inf"),
        "t": {"with space": [1, 2.5, {"x": True}], "list": [[1, 2], []]},
    }
    back = tomllib.loads(toml_dumps(odd))
    assert back == odd and str(back["neg"]) == "-0.0"


def test_expansion_order_labels_and_keys(tmp_path):
    sweep = load_sweep(_sweep_file(tmp_path, "small", SMALL))
    jobs = sweep.jobs()
    assert [(j.params["body.occupant_mass"], j.system, j.gains) for j in jobs] == [
        (55.0, "passive", None),
        (55.0, "active", GAINS),
        (90.0, "passive", None),
        (90.0, "active", GAINS),
    ]
    assert len({j.key for j in jobs}) == 4
    assert [j.key for j in load_sweep(sweep.path).jobs()] == [j.key for j in jobs]  # stable
    assert jobs[0].resolved["design"]["body"]["occupant_mass"] == 55.0
    assert jobs[0].resolved["design"]["name"] == "seat_x_AT1x"  # the base's, not the temp file's
    assert "../data/spectra/AT1x.csv" in jobs[0].resolved["files"]


def test_the_key_follows_the_contents_of_the_files_a_design_names(tmp_path):
    (tmp_path / "designs").mkdir()
    (tmp_path / "data" / "spectra").mkdir(parents=True)
    spectrum = tmp_path / "data" / "spectra" / "AT1x.csv"
    spectrum.write_bytes((REPO / "data" / "spectra" / "AT1x.csv").read_bytes())
    (tmp_path / "designs" / "d.toml").write_text(AT1X.read_text())
    path = tmp_path / "s.toml"
    path.write_text('design = "designs/d.toml"\njob = "pareto"\nsystems = ["active"]\n')
    key = load_sweep(path).jobs()[0].key
    with spectrum.open("a") as f:
        f.write("\n")  # same numbers, other bytes: the job is no longer the same
    assert load_sweep(path).jobs()[0].key != key


def test_a_mass_variation_is_the_presets_own_scaling(tmp_path):
    """m1 and the suspension stay, m2, m3 and the body's c, d scale with M (docs/science.md §1)."""
    job = load_sweep(_sweep_file(tmp_path, "small", SMALL)).jobs()[0]
    from workbench.sweep import load_varied

    design = load_varied(job.spec(), tmp_path)
    p = design.parameters
    r = 55.0 / 90.0
    assert p["m1"] == 30.0 and p["cs"] == 15000.0 and p["ds"] == 1000.0
    assert p["m2"] == pytest.approx(40.0 * r) and p["m3"] == pytest.approx(15.0 * r)
    assert p["c12"] == pytest.approx(25e3 * r) and p["d23"] == pytest.approx(200.0 * r)
    assert p == pytest.approx(seated_x_3dof(55.0).parameters() | {"cs": 15e3, "ds": 1e3})
    assert design.excitation.spectrum_source == str(REPO / "designs" / "../data/spectra/AT1x.csv")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('job = "evaluate"\nsystems = ["active"]\n', "gains: missing"),
        ('job = "pareto"\nsystems = ["passive"]\n', "passive seat has no gains"),
        ('job = "pareto"\nsystems = ["rocket"]\n', "'rocket'"),
        ('job = "fly"\nsystems = ["active"]\n', "job: 'fly'"),
        ('systems = ["active"]\n[vary]\n"body.occupant_mass" = 55.0\n', "non-empty list"),
        ('systems = ["active"]\n[vary]\n"axis.x" = [1, 2]\n', "'axis' is a value"),
        ('systems = ["active"]\n[vary]\n"tfe" = [1, 2]\n', "column of the results"),
        ('systems = ["active"]\n[vary]\n"body.occupant_mass" = [55, 55]\n', "values repeat"),
        ('systems = ["active"]\nspeed = 3\n', "speed: unknown key"),
    ],
)
def test_sweep_file_mistakes_name_the_key(tmp_path, text, message):
    with pytest.raises(InputError, match="s.toml") as err:
        load_sweep(_sweep_file(tmp_path, "s", text))
    assert message in str(err.value)


# -- running: executors, the store, failures ---------------------------------------------------
def test_local_sweep_gives_the_numbers_of_the_design_itself(small):
    sweep, result = small
    assert result.ok and len(result.computed) == 4 and result.reused == ()
    t = result.table
    assert list(t.columns[:5]) == ["job", "kind", "body.occupant_mass", "system", "k1"]
    assert "seconds" not in t.columns  # results only; timings are a separate file
    passive90 = t[(t["system"] == "passive") & (t["body.occupant_mass"] == 90.0)].iloc[0]
    assert passive90["tfe"] == pytest.approx(1.104, rel=0.03)  # paper Table 1, passive AT1x
    assert passive90["travel"] == pytest.approx(5.3e-3, rel=0.2)
    # Each row is exactly what the design, varied by hand (its body swapped for the
    # preset at 55 kg, no TOML involved), gives in this process.
    base = load_design(AT1X)
    design55 = replace(base, body=replace(base.body, model=seated_x_3dof(55.0)))
    ev = design55.gain_evaluator("active")(*GAINS)
    active55 = t[(t["system"] == "active") & (t["body.occupant_mass"] == 55.0)].iloc[0]
    assert active55["tfe"] == ev.tfe and active55["travel"] == ev.travel
    assert active55["tfe"] != t[(t["system"] == "active")]["tfe"].iloc[1]  # the mass matters
    back = pd.read_parquet(result.files["table_parquet"])
    pd.testing.assert_frame_equal(back, t)
    timings = pd.read_csv(result.files["timings"])
    assert (timings["seconds"] > 0).all() and timings["computed_now"].all()
    assert Path(result.files["figure"]).stat().st_size > 0


def test_dask_local_cluster_gives_the_identical_table(small, tmp_path):
    sweep, local = small
    result = run_sweep(sweep, out=tmp_path, executor="dask", workers=2)
    assert result.ok and len(result.computed) == 4
    pd.testing.assert_frame_equal(result.table, local.table, check_exact=True)
    assert (
        Path(result.files["table_csv"]).read_bytes() == Path(local.files["table_csv"]).read_bytes()
    )
    assert set(pd.read_csv(result.files["timings"])["executor"]) == {"dask"}


def test_a_dask_worker_killed_mid_sweep_loses_nothing(small, tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    monkeypatch.chdir(tmp_path)  # the killed worker's CasADi JIT files stay here
    _, local = small
    path = _sweep_file(tmp_path, "kill", SMALL.replace("gains = [[", "gains = [[-3000.0, 0.0], ["))
    sweep = load_sweep(path)
    killed: list[int] = []
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)

        def kill_a_busy_worker(record, counts):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys and w in pids]
            assert busy, "no worker was running a job after the first record"
            killed.append(pids[busy[0]])
            os.kill(killed[0], signal.SIGKILL)

        result = run_sweep(
            sweep,
            out=tmp_path / "out",
            executor="dask",
            scheduler=cluster.scheduler_address,
            on_record=kill_a_busy_worker,
        )
    assert killed and len(result.computed) == 6
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)
    assert result.ok and len(result.table) == 6  # the full table
    same = result.table.set_index("job").loc[local.table["job"]].reset_index()
    pd.testing.assert_frame_equal(same, local.table, check_exact=True)


def test_an_interrupted_sweep_reruns_only_the_unfinished_jobs(tmp_path):
    text = SMALL.replace("gains = [[", "gains = [[-3000.0, 0.0], [-8000.0, -1000.0], [")
    path = _sweep_file(tmp_path, "sigint", text)
    sweep = load_sweep(path)
    assert len(sweep.jobs()) == 8
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "sweep",
            str(path),
            "--out",
            str(out),
            "--workers",
            "2",
        ],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        # SIGINT at its default in the child: a test run started in the background (e.g.
        # `nohup ... &`) ignores SIGINT, its children inherit that, and the sweep ran on
        # to its end
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if "[2/8 done" in line:
            proc.send_signal(signal.SIGINT)
            break
    _, rest = proc.communicate(timeout=60)
    assert proc.returncode == 130, "".join(lines) + rest
    assert "interrupted" in rest
    finished = {p.name[:-5] for p in (out / "jobs").glob("*.json") if ".timing" not in p.name}
    assert 2 <= len(finished) < 8
    mtimes = {k: (out / "jobs" / f"{k}.json").stat().st_mtime_ns for k in finished}
    result = run_sweep(sweep, out=out, executor="local", workers=2)
    assert set(result.reused) == finished
    assert len(result.computed) == 8 - len(finished)  # only the unfinished jobs
    assert not set(result.computed) & finished
    assert {k: (out / "jobs" / f"{k}.json").stat().st_mtime_ns for k in finished} == mtimes
    assert result.ok and len(result.table) == 8
    again = run_sweep(sweep, out=out, executor="serial")
    assert again.computed == () and again.table.equals(result.table)


def test_failed_jobs_are_recorded_and_do_not_stop_the_others(tmp_path, capsys):
    text = """
job = "evaluate"
systems = ["active"]
gains = [[-5000.0, -2000.0], [1000000.0, 0.0]]
[vary]
"body.occupant_mass" = [-5.0, 90.0]
"""
    path = _sweep_file(tmp_path, "bad", text)
    from workbench.cli import main

    argv = ["sweep", str(path), "--executor", "serial", "--out", str(tmp_path), "--json"]
    assert main(argv) == 1  # some jobs failed: the exit code says so
    out, err = capsys.readouterr()
    summary = json.loads(out)  # exactly one JSON object on stdout
    assert summary["jobs"] == 4 and summary["computed"] == 4 and len(summary["failed"]) == 3
    assert "3 failed" in err
    failures = pd.read_csv(tmp_path / "failures.csv")
    assert len(failures) == 3
    bad_mass = failures[failures["body.occupant_mass"] == -5.0]["reason"]
    assert len(bad_mass) == 2 and bad_mass.str.contains("occupant_mass").all()
    assert bad_mass.str.contains("-5.0 kg is impossible").all()
    unstable = failures[failures["body.occupant_mass"] == 90.0]["reason"].iloc[0]
    assert unstable.startswith("unstable gains k1 1e+06")
    table = pd.read_csv(tmp_path / "sweep.csv")
    assert list(table["status"]) == ["ok", "unstable"]  # the 90 kg rows, with their status
    assert table["tfe"].iloc[0] < 1.0 and pd.isna(table["tfe"].iloc[1])
    sweep = load_sweep(path)
    assert run_sweep(sweep, out=tmp_path, executor="serial").computed == ()  # kept
    again = run_sweep(sweep, out=tmp_path, executor="serial", retry_failed=True)
    assert len(again.computed) == 3 and len(again.failed) == 3


def test_an_excitation_variation_is_the_other_input_design(tmp_path):
    """AT1x's design with AT2x's excitation table is designs/seat_x_AT2x.toml, number for number."""
    text = """
job = "evaluate"
systems = ["passive"]
[vary]
excitation = [
  { label = "AT2x", spectrum = "../data/spectra/AT2x.csv", rms = 0.4223 },
]
"""
    result = run_sweep(
        load_sweep(_sweep_file(tmp_path, "exc", text)), out=tmp_path, executor="serial"
    )
    row = result.table.iloc[0]
    assert row["excitation"] == "AT2x"
    summary = load_design(REPO / "designs" / "seat_x_AT2x.toml").simulate("passive").summary()
    assert row["tfe"] == summary["tfe"] and row["travel"] == summary["travel"]
    assert row["tfe"] == pytest.approx(1.132, rel=0.03)  # paper Table 1, passive AT2x
    assert row["travel"] == pytest.approx(6.9e-3, rel=0.2)


def test_run_job_reports_a_broken_spec_as_a_failure_not_an_exception(tmp_path):
    job = load_sweep(_sweep_file(tmp_path, "small", SMALL)).jobs()[1]
    spec = job.spec()
    spec["resolved"] = json.loads(json.dumps(spec["resolved"]))
    spec["resolved"]["design"]["active"]["element"] = "../data/actuators/none.json"
    record = run_job(spec)["record"]
    assert record["status"] == "failed" and record["cause"] == "job"
    assert "none.json does not exist" in record["reason"]
    assert str(REPO / "designs") in record["reason"]  # named as the base design names it
    assert "workbench-job-" not in record["reason"]


def test_what_a_worker_prints_during_a_job_goes_to_its_log(tmp_path, capfd):
    from workbench.sweep import captured_output

    with captured_output(tmp_path) as captured:
        os.write(2, b"CasADi - WARNING(NaN detected)\n")  # as C++ code writes it
        os.write(1, b"on stdout\n")
    assert captured["text"] == "CasADi - WARNING(NaN detected)\non stdout\n"
    os.write(2, b"after\n")  # the descriptors are back
    assert capfd.readouterr().err == "after\n"
    assert not list(tmp_path.iterdir())


def test_bad_executor_arguments_are_input_errors(tmp_path):
    sweep = load_sweep(_sweep_file(tmp_path, "small", SMALL))
    with pytest.raises(InputError, match="executor 'threads'"):
        run_sweep(sweep, out=tmp_path, executor="threads")
    with pytest.raises(InputError, match="needs the dask executor"):
        run_sweep(sweep, out=tmp_path, executor="local", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(InputError, match="--workers 0"):
        run_sweep(sweep, out=tmp_path, workers=0)
