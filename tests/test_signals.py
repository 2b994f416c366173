"""Tests of workbench.identify.signals and the raw-signal path of record studies: CSV
with and without a header and with every delimiter, MAT variables, units against their
definitions, velocity derived without phase lag, resampling, rebuilt time, trimming,
splitting, the bad inputs (exit code 2), and the UTFSM records read raw."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import io as sio
from scipy import signal as sps

from workbench.cli import main
from workbench.errors import InputError
from workbench.identify.records import fit_records, load_record, load_records, load_study
from workbench.identify.signals import (
    MatSelection,
    SignalSpec,
    VelocityFilter,
    derive_velocity,
    input_unit_factor,
    mat_selection,
    parse_signal_spec,
    read_signals,
    read_table,
    resample,
    unit_factor,
)

RATE = 200.0  # Hz


def _damper(n: int = 400, amp_mm: float = 2.0, freq: float = 3.0, seed: int = 0) -> dict:
    """A sine stroke and the force of F = c v + f0 tanh(v/v0) (c 800 N s/m, f0 100 N,
    v0 5 mm/s), with seeded noise of 1 N: SI arrays at 200 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    x = amp_mm * 1e-3 * np.sin(2 * np.pi * freq * t)
    v = amp_mm * 1e-3 * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t)
    force = 800.0 * v + 100.0 * np.tanh(v / 5e-3) + rng.normal(0.0, 1.0, n)
    return {"t": t, "x": x, "v": v, "F": force}


def _csv(path: Path, columns: list[tuple[str, np.ndarray]], delim: str, header: bool) -> None:
    lines = [delim.join(name for name, _ in columns)] if header else []
    for k in range(columns[0][1].size):
        lines.append(delim.join(repr(float(vals[k])) for _, vals in columns))
    path.write_text("\n".join(lines) + "\n")


def _study(tmp_path: Path, signals: str, records: str, extra: str = "") -> Path:
    path = tmp_path / "raw.toml"
    path.write_text(
        f'model = "mr_tanh"\ndata_root = "data"\nstarts = 1\nreference = false\n{extra}\n'
        f"[signals]\n{signals}\n{records}"
    )
    return path


# -- units -----------------------------------------------------------------------------------
def test_unit_factors_follow_their_definitions():
    # SI brochure / ISO 80000: 1 mm = 1e-3 m, 1 cm = 1e-2 m, 1 kN = 1e3 N, 1 bar = 1e5 Pa
    assert unit_factor("x", "mm") == 1e-3
    assert unit_factor("x", "cm") == 1e-2
    assert unit_factor("v", "cm/s") == 1e-2
    assert unit_factor("v", "mm/s") == 1e-3
    assert unit_factor("F", "kN") == 1e3
    assert unit_factor("t", "ms") == 1e-3
    assert input_unit_factor("bar", "Pa") == 1e5
    assert input_unit_factor("kPa", "Pa") == 1e3
    assert input_unit_factor("mA", "A") == 1e-3
    assert input_unit_factor("V", "V") == 1.0
    with pytest.raises(InputError, match="signals.units.x.*'inch'.*'mm'"):
        unit_factor("x", "inch", "signals.units.x")
    with pytest.raises(InputError, match="'bar' is a unit of Pa, not of A"):
        input_unit_factor("bar", "A")


def test_units_convert_a_file_in_cm_kn_ms_to_si(tmp_path):
    d = _damper(50)
    path = tmp_path / "r.csv"
    _csv(path, [("t", d["t"] * 1e3), ("x", d["x"] * 1e2), ("F", d["F"] / 1e3)], ",", True)
    spec = parse_signal_spec(
        {
            "columns": {"t": "t", "x": "x", "F": "F"},
            "units": {"t": "ms", "x": "cm", "F": "kN"},
        }
    )
    sig = read_signals(path, spec)
    np.testing.assert_allclose(sig.t, d["t"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sig.x, d["x"], rtol=1e-12)
    np.testing.assert_allclose(sig.force, d["F"], rtol=1e-12)


# -- CSV -------------------------------------------------------------------------------------
@pytest.mark.parametrize("delim", [",", ";", "\t", " "])
@pytest.mark.parametrize("header", [True, False])
def test_csv_every_delimiter_with_and_without_header(tmp_path, delim, header):
    d = _damper(60)
    path = tmp_path / "r.txt"
    # file order F, t, x: the map picks by name (header) or by position
    _csv(path, [("Force_N", d["F"]), ("time", d["t"]), ("disp_mm", d["x"] * 1e3)], delim, header)
    names = (
        {"Force_N": "F", "time": "t", "disp_mm": "x"} if header else {"1": "F", "2": "t", "3": "x"}
    )
    spec = parse_signal_spec(
        {"columns": names, "units": {"x": "mm"}, "velocity_filter": {"method": "central"}}
    )
    sig = read_signals(path, spec, derive=True)  # delimiter and header sniffed
    expected = {",": ",", ";": ";", "\t": "tab", " ": "whitespace"}[delim]
    assert sig.info["delimiter"] == expected
    assert sig.info["header"] is header
    np.testing.assert_allclose(sig.x, d["x"], rtol=1e-12)
    np.testing.assert_allclose(sig.force, d["F"], rtol=1e-12)
    assert sig.info["rate_hz"] == pytest.approx(RATE)
    # declared instead of sniffed: the same numbers
    declared = parse_signal_spec(
        {
            "columns": names,
            "units": {"x": "mm"},
            "delimiter": {"\t": "tab", " ": "whitespace"}.get(delim, delim),
            "header": header,
        }
    )
    np.testing.assert_array_equal(read_signals(path, declared).force, sig.force)


def test_csv_decimal_comma_and_skipped_rows(tmp_path):
    path = tmp_path / "eu.csv"
    path.write_text("logger v2\nt;x;F\n0,000;1,5;10,0\n0,005;2,5;11,0\n0,010;3,5;12,5\n")
    table = read_table(path, decimal=",", skip_rows=1)
    assert table.names == ("t", "x", "F")
    np.testing.assert_array_equal(table.data[:, 2], [10.0, 11.0, 12.5])
    np.testing.assert_array_equal(table.lines, [3, 4, 5])


def _lab_csv(path: Path, d: dict, header: bool) -> list[str]:
    """A lab logger's CSV: t, an unmapped column empty on all but every 7th line, x in mm,
    F; every line ends in a comma (the header too). Returns the lines written."""
    lines = ["t,temp_C,x_mm,F_N,"] if header else []
    for k in range(d["t"].size):
        temp = f"{20.0 + 0.01 * k:.4f}" if k % 7 == 0 else ""
        t, x_mm, force = (float(v) for v in (d["t"][k], d["x"][k] * 1e3, d["F"][k]))
        lines.append(f"{t!r},{temp},{x_mm!r},{force!r},")
    path.write_text("\n".join(lines) + "\n")
    return lines


@pytest.mark.parametrize("header", [True, False])
def test_unmapped_empty_cells_and_trailing_commas_are_accepted(tmp_path, header):
    # issue 20: "…,2.2554,,7.5231,…" with a comma at every line's end was refused at line 3
    d = _damper(80)
    path = tmp_path / "lab.csv"
    lines = _lab_csv(path, d, header)
    assert lines[int(header) + 1].split(",")[1] == "" and lines[-1].endswith(",")
    names = {"t": "t", "x_mm": "x", "F_N": "F"} if header else {"1": "t", "3": "x", "4": "F"}
    sig = read_signals(path, parse_signal_spec({"columns": names, "units": {"x": "mm"}}))
    assert sig.info["delimiter"] == "," and sig.info["header"] is header
    np.testing.assert_array_equal(sig.t, d["t"])
    np.testing.assert_allclose(sig.x, d["x"], rtol=1e-12)
    np.testing.assert_array_equal(sig.force, d["F"])
    # the table: four columns (the trailing comma is none), only those asked for read
    table = read_table(path, columns=["4", "1"])
    assert table.ncols == 4 and table.positions == (3, 0)
    np.testing.assert_array_equal(table.data[:, 0], d["F"])
    np.testing.assert_array_equal(table.data[:, 1], d["t"])
    # asked for, the mostly empty column is refused at its first empty cell
    first_empty = int(header) + 2  # 1-based line of the second data row
    with pytest.raises(InputError, match=rf"lab.csv: line {first_empty}: empty cell in column"):
        read_table(path, columns=["2"])


def test_an_empty_cell_in_a_mapped_column_is_refused_naming_line_and_column(tmp_path, capsys):
    data = tmp_path / "data"
    data.mkdir()
    d = _damper(60)
    lines = ["time,stroke_mm,force_N,note,"]
    for k in range(60):
        force = "" if k == 9 else repr(float(d["F"][k]))  # data row 10: line 11 of the file
        lines.append(f"{float(d['t'][k])!r},{float(d['x'][k]) * 1e3!r},{force},,")
    (data / "gap.csv").write_text("\n".join(lines) + "\n")
    signals = (
        'columns = { time = "t", stroke_mm = "x", force_N = "F" }\nunits = { x = "mm" }\n'
        'velocity_filter = { method = "central" }\n'
    )
    study = _study(tmp_path, signals, '[[records]]\nfile = "gap.csv"\ncurrent = 0.5\n')
    message = r"gap.csv: line 11: empty cell in column 'force_N' \(3, quantity 'F'\)"
    with pytest.raises(InputError, match=message):
        load_records(load_study(study))
    assert main(["-q", "identify", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "line 11: empty cell in column 'force_N'" in err and "Traceback" not in err
    # a mapped column that is not a number is named the same way
    (data / "gap.csv").write_text("\n".join(lines).replace(",,,", ",n/a,,", 1) + "\n")
    with pytest.raises(InputError, match=r"line 11: not a number in column 'force_N'.*'n/a'"):
        load_records(load_study(study))


def test_a_mat_matrix_column_is_addressed_by_name_and_index(tmp_path):
    d = _damper(120)
    # a logger matrix: one channel per column, t | x (mm) | F; and the same as channel rows
    logger = np.column_stack([d["t"], d["x"] * 1e3, d["F"]])
    path = tmp_path / "logger.mat"
    sio.savemat(path, {"logger": logger, "channels": logger.T, "x_col": d["x"][:, None]})
    spec = parse_signal_spec(
        {
            "columns": {"logger[:, 0]": "t", "logger[:, 1]": "x", "logger[:, 2]": "F"},
            "units": {"x": "mm"},
        }
    )
    sig = read_signals(path, spec)
    np.testing.assert_array_equal(sig.t, d["t"])
    np.testing.assert_allclose(sig.x, d["x"], rtol=1e-15)
    np.testing.assert_array_equal(sig.force, d["F"])
    assert sig.info["variables"]["logger[:, 1]"] == "x"
    # rows of the transposed matrix, and a column vector's only column, give the same
    rows = parse_signal_spec(
        {"columns": {"x_col[:, 0]": "x", "channels[2, :]": "F"}, "sample_rate": RATE}
    )
    by_rows = read_signals(path, rows)
    np.testing.assert_array_equal(by_rows.x, d["x"])
    np.testing.assert_array_equal(by_rows.force, d["F"])
    assert mat_selection("logger[:, 1]") == MatSelection("logger", 1, 1)
    assert mat_selection("F [kN]") == MatSelection("F [kN]")  # a CSV header name, whole


@pytest.mark.parametrize(
    ("columns", "message"),
    [
        (
            {"logger[:, 3]": "x"},
            r"column 3 of 'logger' is out of range: .*\(120, 3\), columns 0 to 2",
        ),
        ({"logger[120, :]": "x"}, r"row 120 of 'logger' is out of range: .*rows 0 to 119"),
        ({"logger[:, -1]": "x"}, r"column -1 of 'logger' is out of range"),
        ({"cube[:, 0]": "x"}, r"column 0 of 'cube': the variable has shape \(4, 30, 2\).*2-D"),
        ({"row[:, 0]": "x"}, r"column 0 of 'row' holds 1 value.*read whole as 'row'"),
        ({"logger": "x"}, r"'logger' has shape \(120, 3\).*'logger\[:, j\]'"),
        ({"logger[1]": "x"}, r"variable 'logger\[1\]'.*not in the MAT file.*name\[:, j\]"),
        ({"nolog[:, 1]": "x"}, r"variable 'nolog'.*it holds \['cube', 'logger', 'row'\]"),
    ],
)
def test_a_mat_matrix_column_out_of_range_or_not_2d_is_refused(tmp_path, columns, message):
    d = _damper(120)
    path = tmp_path / "logger.mat"
    sio.savemat(
        path,
        {
            "logger": np.column_stack([d["t"], d["x"], d["F"]]),
            "cube": np.zeros((4, 30, 2)),
            "row": d["x"][None, :],
        },
    )
    spec = parse_signal_spec({"columns": {**columns, "row": "F"}, "sample_rate": RATE})
    with pytest.raises(InputError, match=message) as info:
        read_signals(path, spec)
    assert "logger.mat" in str(info.value)


def test_the_matrix_form_in_a_csv_says_it_addresses_a_mat_file(tmp_path):
    d = _damper(30)
    path = tmp_path / "r.csv"
    _csv(path, [("x", d["x"]), ("F", d["F"])], ",", True)
    spec = parse_signal_spec({"columns": {"data[:, 0]": "x", "F": "F"}, "sample_rate": RATE})
    with pytest.raises(InputError, match=r"'data\[:, 0\]'.*quantity 'x'.*MAT file's column 0"):
        read_signals(path, spec)


# -- velocity --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "filt",
    [
        VelocityFilter("butterworth", cutoff_hz=20.0, order=4),
        VelocityFilter("savgol", window_s=0.05, polyorder=3),
        VelocityFilter("central"),
    ],
)
def test_derived_velocity_of_a_sine_has_no_phase_lag(filt):
    f, amp = 2.0, 5e-3
    t = np.arange(1000) / RATE
    x = amp * np.sin(2 * np.pi * f * t)
    v_true = amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t)
    v = derive_velocity(t, x, filt)
    inner = (t > 0.5) & (t < t[-1] - 0.5)
    # central differences: gain sin(w dt)/(w dt) = 1 - 6.6e-4 at 2 Hz, 200 Hz; the
    # Butterworth pass at 20 Hz changes 2 Hz by 1e-8, Savitzky-Golay cubic by < 1e-3
    err = np.max(np.abs(v - v_true)[inner]) / np.max(np.abs(v_true))
    assert err < 1.5e-3
    # zero crossings (down-going) at t = (2k + 1)/(4 f): found by linear interpolation
    k = np.nonzero((v[:-1] > 0) & (v[1:] <= 0) & inner[:-1])[0]
    crossings = t[k] + v[k] / (v[k] - v[k + 1]) / RATE
    expected = (np.round((crossings * 4 * f - 1) / 2) * 2 + 1) / (4 * f)
    assert crossings.size >= 4
    assert np.max(np.abs(crossings - expected)) < 2e-5  # < 0.4 % of a 5 ms sample


def test_the_zero_crossing_check_sees_a_causal_filter_lag():
    # the same low-pass run forwards only lags by 20 ms at 2 Hz (the phase of a 4th-order
    # Butterworth at 20 Hz): the check above would fail for it (this keeps that test honest)
    t = np.arange(1000) / RATE
    x = 5e-3 * np.sin(2 * np.pi * 2.0 * t)
    b, a = sps.butter(4, 20.0, fs=RATE)
    v = np.gradient(sps.lfilter(b, a, x), t)
    k = np.nonzero((v[:-1] > 0) & (v[1:] <= 0) & (t[:-1] > 0.5))[0]
    lag = t[k] + v[k] / (v[k] - v[k + 1]) / RATE - (np.round((t[k] * 8 - 1) / 2) * 2 + 1) / 8
    assert np.min(np.abs(lag)) > 5e-3


def test_derived_velocity_filter_reduces_noise_against_plain_differences():
    rng = np.random.default_rng(1)
    t = np.arange(2000) / RATE
    v_true = 5e-3 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t)
    x = 5e-3 * np.sin(2 * np.pi * 2.0 * t) + rng.normal(0.0, 5e-6, t.size)  # 5 um noise
    inner = slice(100, -100)
    raw = derive_velocity(t, x, VelocityFilter("central"))
    lp = derive_velocity(t, x, VelocityFilter("butterworth", cutoff_hz=10.0))
    rms = [np.sqrt(np.mean((v - v_true)[inner] ** 2)) for v in (raw, lp)]
    # white noise through central differences: sigma/(sqrt(2) dt) = 0.71 mm/s
    assert rms[0] == pytest.approx(5e-6 / np.sqrt(2) * RATE, rel=0.1)
    assert rms[1] < 0.25 * rms[0]


# -- rates, resampling, time -----------------------------------------------------------------
def test_resample_keeps_a_band_limited_signal():
    t_hi = np.arange(5000) / 1000.0
    y = resample(np.sin(2 * np.pi * 3.0 * t_hi), 1000.0, 200.0)
    t_lo = np.arange(y.size) / 200.0
    assert y.size == 1000
    inner = slice(20, -20)
    assert np.max(np.abs(y - np.sin(2 * np.pi * 3.0 * t_lo))[inner]) < 1e-3
    with pytest.raises(ValueError, match="not a fraction"):
        resample(y, 1000.0, 210.7)


def test_mat_signals_at_different_rates_are_resampled(tmp_path):
    d = _damper(400)  # 2 s at 200 Hz
    t_hi = np.arange(2000) / 1000.0
    f_hi = np.interp(t_hi, d["t"], d["F"])
    path = tmp_path / "r.mat"
    sio.savemat(path, {"pos": d["x"][:, None], "load": f_hi})  # a column and a row vector
    base = {"columns": {"pos": "x", "load": "F"}, "sample_rates": {"x": 200.0, "F": 1000.0}}
    with pytest.raises(InputError, match="different rates.*x 200 Hz, F 1000 Hz.*resample"):
        read_signals(path, parse_signal_spec(base))
    sig = read_signals(path, parse_signal_spec({**base, "resample": 200.0}))
    assert sig.t.size == 400
    np.testing.assert_array_equal(sig.x, d["x"])
    # the FIR low-pass (cut at 100 Hz) against the 200 Hz samples themselves: the
    # noise above 100 Hz of the interpolated force is removed, the rest kept
    smooth = d["F"] - (d["F"] - 800.0 * d["v"] - 100.0 * np.tanh(d["v"] / 5e-3))
    assert np.sqrt(np.mean((sig.force - smooth)[20:-20] ** 2)) < 1.2  # noise 1 N rms
    # durations that do not match: the force declared at 500 Hz would last 4 s
    bad = {**base, "sample_rates": {"x": 200.0, "F": 500.0}, "resample": 200.0}
    with pytest.raises(InputError, match="cannot be reconciled.*'F' lasts 4 s") as info:
        read_signals(path, parse_signal_spec(bad))
    assert "r.mat" in str(info.value)


def test_time_rebuilt_from_the_sample_rate(tmp_path):
    d = _damper(100)
    path = tmp_path / "coarse.csv"
    _csv(path, [("t", np.round(d["t"], 2)), ("x", d["x"]), ("F", d["F"])], ",", True)
    spec = {"columns": {"t": "t", "x": "x", "F": "F"}}
    with pytest.raises(InputError, match="repeated values.*sample_rate"):
        read_signals(path, parse_signal_spec(spec))
    sig = read_signals(path, parse_signal_spec({**spec, "sample_rate": 200.0}))
    np.testing.assert_allclose(sig.t, d["t"], atol=1e-12)
    assert "rebuilt" in sig.info["time"]
    with pytest.raises(InputError, match="sample_rate' = 300 Hz cannot be reconciled"):
        read_signals(path, parse_signal_spec({**spec, "sample_rate": 300.0}))
    # no time column at all
    none = tmp_path / "none.csv"
    _csv(none, [("x", d["x"]), ("F", d["F"])], ",", False)
    sig = read_signals(
        none, parse_signal_spec({"columns": {"1": "x", "2": "F"}, "sample_rate": 50})
    )
    np.testing.assert_allclose(sig.t, np.arange(100) / 50.0)


def test_trim_and_split_roles(tmp_path):
    (tmp_path / "data").mkdir()
    d = _damper(600)  # 3 s
    _csv(tmp_path / "data" / "a.csv", [("t", d["t"]), ("x", d["x"]), ("F", d["F"])], ",", True)
    signals = (
        'columns = { t = "t", x = "x", F = "F" }\n'
        'velocity_filter = { method = "butterworth", cutoff_hz = 30.0 }\n'
        "trim = [0.5, 2.5]\nsplit = 0.75\n"
    )
    study = load_study(_study(tmp_path, signals, '[[records]]\nfile = "a.csv"\ncurrent = 0.5\n'))
    assert [(r.label, r.role) for r in study.records] == [
        ("a.csv:fit", "fit"),
        ("a.csv:validate", "validate"),
    ]
    fit, val = load_records(study)
    assert (fit.file, val.file) == ("a.csv:fit", "a.csv:validate")
    assert fit.t[0] == pytest.approx(0.5) and val.t[-1] == pytest.approx(2.5)
    assert fit.t.size + val.t.size == 401  # 2 s at 200 Hz, both ends kept
    assert val.t[0] == pytest.approx(0.5 + 0.75 * 2.0)  # the cut at 75 % of the trimmed 2 s
    # velocity derived over the whole record before trimming: no filter edge at 0.5 s
    np.testing.assert_allclose(fit.v, d["v"][100:400], atol=2e-3 * d["v"].max())
    js = study.to_json()
    assert js["signals"]["trim_s"] == [0.5, 2.5]
    assert js["signals"]["split"] == {"fraction": 0.75}
    assert [r.get("part") for r in js["records"]] == ["fit", "validate"]
    with pytest.raises(InputError, match=r"records\[0\].role.*split record has both roles"):
        load_study(
            _study(tmp_path, signals, '[[records]]\nfile = "a.csv"\ncurrent = 0.5\nrole = "fit"\n')
        )


# -- MAT against CSV: the same data, the same fit --------------------------------------------
def test_mat_and_csv_versions_give_the_same_parameters(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    recs = {"a": _damper(300, 2.0, 3.0, seed=2), "b": _damper(300, 4.0, 2.0, seed=3)}
    for name, d in recs.items():
        # the same data, in mm and kN: a CSV with semicolons and a header, and a MAT file
        # whose variables carry the header's names (a row, a column and a 1-D vector)
        cols = {"time_s": d["t"], "stroke_mm": d["x"] * 1e3, "force_kN": d["F"] / 1e3}
        _csv(data / f"{name}.csv", list(cols.items()), ";", True)
        sio.savemat(
            data / f"{name}.mat",
            {
                "time_s": cols["time_s"][None, :],
                "stroke_mm": cols["stroke_mm"][:, None],
                "force_kN": cols["force_kN"],
            },
        )
    # one [signals] table for both: the format follows the file's extension
    signals = (
        'columns = { time_s = "t", stroke_mm = "x", force_kN = "F" }\n'
        'units = { x = "mm", F = "kN" }\n'
        'velocity_filter = { method = "butterworth", cutoff_hz = 30.0 }\n'
    )
    results, loaded = [], []
    for ext in ("csv", "mat"):
        recs_text = "".join(
            f'[[records]]\nfile = "{n}.{ext}"\ncurrent = {c}\n' for n, c in (("a", 0.2), ("b", 0.6))
        )
        study = load_study(_study(tmp_path, signals, recs_text))
        loaded.append(load_records(study))
        results.append(fit_records(study, loaded[-1], progress=lambda _: None))
    for r_csv, r_mat in zip(*loaded, strict=True):
        for attr in ("t", "x", "v", "force"):
            np.testing.assert_allclose(getattr(r_mat, attr), getattr(r_csv, attr), rtol=1e-14)
    csv_fit, mat_fit = results
    assert csv_fit.converged and mat_fit.converged
    for name, value in csv_fit.parameters.items():
        assert mat_fit.parameters[name] == pytest.approx(value, rel=1e-6, abs=1e-9), name
    # and the fit finds the force law the data came from (noise 1 N on up to ~180 N)
    assert csv_fit.mean_nrmse() < 0.03
    out = csv_fit.write(tmp_path / "out")
    report = (out / "report.md").read_text()
    assert "- signals: format auto, delimiter auto, header detected" in report
    assert "Butterworth low-pass order 4 at 30 Hz" in report
    summary = json.loads((out / "summary.json").read_text())
    assert summary["spec"]["study"]["signals"]["columns"]["stroke_mm"] == "x"


# -- bad input: named, and exit code 2 -------------------------------------------------------
def _bad_cases(tmp_path: Path) -> dict[str, tuple[str, str, str]]:
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    d = _damper(200)
    _csv(data / "a.csv", [("t", d["t"]), ("x", d["x"]), ("F", d["F"])], ",", True)
    current = np.where(np.arange(200) % 50 < 25, 0.0, 1.2)  # 1.2 A > the 1 A limit
    _csv(data / "u.csv", [("t", d["t"]), ("x", d["x"]), ("F", d["F"]), ("I", current)], ",", True)
    sio.savemat(data / "a.mat", {"x": d["x"], "F": d["F"]})
    vf = 'velocity_filter = { method = "central" }\n'
    rec = '[[records]]\nfile = "{}"\ncurrent = 0.5\n'
    cases = {
        "missing column": (
            'columns = { t = "t", x = "x", Force = "F" }\n' + vf,
            rec.format("a.csv"),
            r"column 'Force'.*header has \['t', 'x', 'F'\]",
        ),
        "missing variable": (
            'columns = { x = "x", Fz = "F" }\nsample_rate = 200.0\n' + vf,
            rec.format("a.mat"),
            r"variable 'Fz'.*it holds \['F', 'x'\]",
        ),
        "unknown unit": (
            'columns = { t = "t", x = "x", F = "F" }\nunits = { x = "furlong" }\n' + vf,
            rec.format("a.csv"),
            r"signals.units.x.*unknown unit 'furlong'",
        ),
        "rates": (
            'columns = { x = "x", F = "F" }\nsample_rates = { x = 200.0, F = 1000.0 }\n'
            "resample = 200.0\n" + vf,
            rec.format("a.mat"),
            "signals cannot be reconciled",
        ),
        "input range": (
            'columns = { t = "t", x = "x", F = "F", I = "u" }\n' + vf,
            '[[records]]\nfile = "u.csv"\n',
            r"input column 'I'.*1.2 A.*outside the physical range \[0, 1\] A",
        ),
    }
    return cases


@pytest.mark.parametrize(
    "case", ["missing column", "missing variable", "unknown unit", "rates", "input range"]
)
def test_bad_raw_input_is_named_and_exits_2(tmp_path, capsys, case):
    signals, records, message = _bad_cases(tmp_path)[case]
    study = _study(tmp_path, signals, records)
    with pytest.raises(InputError, match=message):
        load_records(load_study(study))
    assert main(["-q", "identify", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
    assert ("raw.toml" in err) or (".csv" in err) or (".mat" in err)


def test_input_column_read_into_the_record_and_clipped_within_tolerance(tmp_path):
    (tmp_path / "data").mkdir()
    d = _damper(200)
    current = np.where(np.arange(200) % 50 < 25, -0.004, 800.0)  # mA, noise below 0
    cols = [("t", d["t"]), ("x", d["x"]), ("F", d["F"]), ("I", current)]
    _csv(tmp_path / "data" / "u.csv", cols, ",", True)
    signals = (
        'columns = { t = "t", x = "x", F = "F", I = "u" }\nunits = { u = "mA" }\n'
        'velocity_filter = { method = "central" }\nu_tolerance = 1e-5\n'
    )
    (rec,) = load_records(load_study(_study(tmp_path, signals, '[[records]]\nfile = "u.csv"\n')))
    assert rec.u is not None
    assert set(np.unique(rec.u)) == {0.0, 0.8}  # mA to A; -4 uA clipped to 0
    assert rec.current == pytest.approx(0.4)  # no current declared: the mean of u
    # what reading did reaches the record and its fit: 200 Hz, the 4 x 25 samples at -4 uA
    assert rec.signals["rate_hz"] == pytest.approx(RATE)
    assert rec.signals["u_clipped_samples"] == int(np.count_nonzero(current < 0)) == 100
    study = load_study(tmp_path / "raw.toml")
    result = fit_records(study, (rec,), progress=lambda _: None)
    assert result.records[0].to_json()["signals"]["u_clipped_samples"] == 100
    row = result.to_frame().iloc[0]
    assert row["rate_hz"] == pytest.approx(RATE) and row["u_clipped_samples"] == 100
    with pytest.raises(InputError, match="signals.units.u.*'bar' is a unit of Pa"):
        load_study(_study(tmp_path, signals.replace('"mA"', '"bar"'), '[[records]]\nfile = "u"\n'))


def test_v73_mat_file_is_refused_clearly(tmp_path):
    # the 128-byte MAT header with version 0x0200 is what marks an HDF5-based v7.3 file
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116, b" ") + b"\0" * 8
    path = tmp_path / "new.mat"
    path.write_bytes(header + b"\x00\x02IM" + b"\0" * 512)
    spec = SignalSpec(columns={"x": "x", "F": "F"}, sample_rate=200.0)
    with pytest.raises(InputError, match="v7.3 \\(HDF5\\)") as info:
        read_signals(path, spec)
    assert "new.mat" in str(info.value)
    path.write_bytes(b"")  # an empty (truncated) file: scipy's MatReadError, named here
    with pytest.raises(InputError, match="new.mat: not a readable MAT file"):
        read_signals(path, spec)


# -- the UTFSM records read raw --------------------------------------------------------------
def test_utfsm_records_read_raw_match_the_plain_path(shared_data, repo):
    plain = load_study(
        repo / "identification" / "utfsm_mr_damper.toml", shared_data / "mr_damper_utfsm"
    )
    raw = load_study(
        repo / "identification" / "utfsm_mr_damper_raw.toml", shared_data / "mr_damper_utfsm"
    )
    assert raw.signals is not None and "v" not in raw.columns and raw.velocity == "derived"
    # one record of each test: 2 mm / 5 Hz, 5 mm / 3 Hz, 25 mm at 0.5 and 0.25 Hz
    for k in (0, 5, 10, 15):
        a = load_record(plain, plain.records[k])
        b = load_record(raw, raw.records[k])
        assert a.file == b.file and a.current == b.current
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_allclose(b.x, a.x, rtol=1e-15)
        np.testing.assert_allclose(b.force, a.force, rtol=1e-15)
        assert b.v_column is None
        # the filtered derivative against plain central differences: < 0.5 % rms
        rel = np.sqrt(np.mean((b.v - a.v) ** 2) / np.mean(a.v**2))
        assert rel < 5e-3, (a.file, rel)


def test_a_record_overrides_the_study_signals_keys(tmp_path):
    (tmp_path / "data").mkdir()
    d = _damper(600)
    for name in ("a", "b"):
        _csv(
            tmp_path / "data" / f"{name}.csv",
            [("t", d["t"]), ("x", d["x"]), ("F", d["F"])],
            ",",
            True,
        )
    signals = 'columns = { t = "t", x = "x", F = "F" }\nvelocity_filter = { method = "central" }\n'
    records = (
        '[[records]]\nfile = "a.csv"\ncurrent = 0.0\n'
        '[[records]]\nfile = "b.csv"\ncurrent = 0.0\nsignals = { trim = [1.0, 2.0] }\n'
    )
    study = load_study(_study(tmp_path, signals, records))
    a, b = load_records(study)
    assert a.t.size == 600 and b.t.size == 201  # 1 s at 200 Hz, both ends
    js = study.to_json()
    assert "signals" not in js["records"][0]
    assert js["records"][1]["signals"]["trim_s"] == [1.0, 2.0]
    assert js["records"][1]["signals"]["columns"] == {"t": "t", "x": "x", "F": "F"}
