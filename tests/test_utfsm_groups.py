"""identification/utfsm_groups.py: the data check behind the leave-one-group-out splits.

Its numbers are read back from the raw UTFSM record files here (numpy alone), and the
contrast it reports is asserted: the 25 mm groups' measured velocity increments are not
monotone in the current, the fitted model's are.
"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def groups(load_script):
    return load_script("identification/utfsm_groups.py")


@pytest.fixture(scope="module")
def rows(groups, shared_data):
    return groups.peak_forces(shared_data / "mr_damper_utfsm")


@pytest.mark.parametrize(
    ("file", "current", "group"),
    [
        ("25mm0x5Hz0x75A.txt", 0.75, "25mm0x5Hz"),
        ("25mm0x25Hz0A.txt", 0.0, "25mm0x25Hz"),
        ("2mm5Hz1A.txt", 1.0, "2mm5Hz"),
        ("other.txt", 0.5, "other.txt"),
    ],
)
def test_group_of_a_file_name(groups, file, current, group):
    assert groups.group_of(file, current) == group


def test_peak_forces_are_the_records_own(rows, shared_data):
    """Every record's largest |F| and half-record extremes equal those of the raw file
    (column 4, N) read by numpy."""
    assert len(rows) == 20
    for r in rows:
        f = np.loadtxt(shared_data / "mr_damper_utfsm" / r["file"])[:, 3]
        h = len(f) // 2
        assert r["peak"] == pytest.approx(np.abs(f).max(), rel=1e-12)
        assert r["first"] == pytest.approx((f[:h].max(), f[:h].min()), rel=1e-12)
        assert r["second"] == pytest.approx((f[h:].max(), f[h:].min()), rel=1e-12)


def test_the_25mm_increments_are_not_monotone_but_the_models_are(groups, rows):
    """Measured (raw files): −8, +84, +183, +89, +80 N at 0 … 1 A, largest at 0.5 A; the
    installed fit's: rising with the current."""
    changes = groups.velocity_changes(rows)
    assert [c[0] for c in changes] == [0.0, 0.25, 0.5, 0.75, 1.0]
    measured = np.array([c[3] for c in changes])
    model = np.array([c[4] for c in changes])
    assert measured == pytest.approx([-8, 84, 183, 89, 80], abs=1.0)
    assert int(np.argmax(measured)) == 2
    assert np.all(np.diff(model) > 0)


def test_a_missing_data_folder_is_named(groups, tmp_path, capsys):
    assert groups.main(["--data-root", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "none" in err and "not a folder" in err
