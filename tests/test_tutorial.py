"""docs/tutorial.md runs as written: every ``$ `` command of its console blocks, in order.

The commands run in a temporary working folder holding a copy of the repository's
designs, data, identification studies and docs, with ``../shared/data`` beside it linked
to the measured data (the rule of tests/conftest.py: fail in CI when it is missing, skip
elsewhere). ``workbench`` is the command line of the package under test. Each command
must exit 0; afterwards the files the tutorial names must exist, and the numbers it
quotes must be the ones the run produced, so the page cannot go stale.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TUTORIAL = REPO / "docs" / "tutorial.md"
COPIED = ("designs", "data", "identification", "docs")


def console_commands(text: str) -> list[str]:
    """The ``$ `` lines of the ```console blocks of a Markdown text, in order.

    Parameters
    ----------
    text : str
        The Markdown source.
    """
    commands, inside = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            inside = line.strip() == "```console"
            continue
        if inside and line.startswith("$ "):
            commands.append(line[2:].strip())
    return commands


def workbench_argv() -> list[str]:
    """How ``workbench`` is called: the command line of the package in this checkout."""
    if (REPO / "workbench" / "__main__.py").is_file():
        return [sys.executable, "-m", "workbench"]
    return [sys.executable, "-c", "import sys; from workbench.cli import main; sys.exit(main())"]


def test_console_blocks_are_parsed():
    text = "a\n```console\n$ workbench run\nout\n```\n```bash\n$ no\n```\n$ no\n"
    assert console_commands(text) == ["workbench run"]


def test_tutorial_runs(shared_data, tmp_path):
    text = TUTORIAL.read_text()
    commands = console_commands(text)
    assert len(commands) >= 5 and all(c.startswith("workbench ") for c in commands)
    work = tmp_path / "workbench"
    for folder in COPIED:
        shutil.copytree(REPO / folder, work / folder)
    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "data").symlink_to(shared_data.resolve(), target_is_directory=True)
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    printed = {}
    for command in commands:
        argv = workbench_argv() + shlex.split(command)[1:]
        done = subprocess.run(argv, cwd=work, env=env, capture_output=True, text=True)
        assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
        printed[command] = done.stdout

    named = set(re.findall(r"`(results/[^`<>\s]+)`", text))
    assert len(named) >= 4
    for path in named:
        assert (work / path).exists(), path
    for name in (
        "summary.json",
        "timeseries_passive.csv",
        "transmissibility_passive.csv",
        "input_psd.png",
        "transmissibility_passive.png",
        "time_history_passive.png",
    ):
        assert (work / "results/tutorial_passive" / name).is_file(), name
    for name in ("records.csv", "parameters.csv", "force_loops.png", "report.md"):
        assert (work / "results/damper_tanh" / name).is_file(), name
    for suffix in ("json", "csv", "png"):
        assert (work / f"results/seat_damper/pareto_semi-active.{suffix}").is_file()
    export = work / "results/seat_damper/export_semi-active"
    for name in (
        "seat_damper_semi_active.h",
        "seat_damper_semi_active.c",
        "seat_damper_semi_active_core.c",
        "seat_damper_semi_active_core.h",
        "design_point.json",
        "README.md",
    ):
        assert (export / name).is_file(), name

    # The numbers the page quotes are those of this run.
    passive = json.loads((work / "results/tutorial_passive/summary.json").read_text())
    passive = passive.get("passive", passive)
    assert "TFE **1.106**" in text and "**5.30 mm**" in text
    assert f"{_find(passive, 'tfe'):.3f}" == "1.106"
    assert f"{_find(passive, 'travel_max') * 1e3:.2f}" == "5.30"
    fit = json.loads((work / "results/damper_tanh/summary.json").read_text())
    validate = [r["nrmse"] for r in fit["records"] if r["role"] == "validate"]
    assert "NRMSE **0.1609**" in text and [f"{v:.4f}" for v in validate] == ["0.1609"]
    gains = next(c for c in commands if "--gains=" in c)
    assert "TFE **0.999** at 2.33 mm" in text
    assert re.search(r"TFE\s+0\.999\n", printed[gains]), printed[gains]
    assert re.search(r"travel max\s+2\.33 mm", printed[gains]), printed[gains]
    assert re.search(r"status\s+ok", printed[gains]), printed[gains]
    front = json.loads((work / "results/seat_damper/pareto_semi-active.json").read_text())
    last = front["points"][-1]
    assert "**0.908** at **3.72 mm**" in text
    assert f"{last['tfe']:.3f}" == "0.908" and f"{last['travel'] * 1e3:.2f}" == "3.72"
    assert "k1 = 122 517 N/m and k2 = −7 766 N s/m" in text
    assert (round(last["k1"]), round(last["k2"])) == (122517, -7766)
    assert "the passive seat has TFE 1.105" in text
    assert f"{front['passive']['tfe']:.3f}" == "1.105"


def _find(doc: dict, key: str) -> float:
    """The first value of ``key`` in a nested JSON document (depth first)."""
    if key in doc and isinstance(doc[key], (int, float)):
        return float(doc[key])
    for value in doc.values():
        if isinstance(value, dict):
            try:
                return _find(value, key)
            except KeyError:
                pass
    raise KeyError(key)


@pytest.mark.parametrize("link", re.findall(r"\]\(([^)#]+)", TUTORIAL.read_text()))
def test_tutorial_links_resolve(link):
    assert (TUTORIAL.parent / link).exists(), link
