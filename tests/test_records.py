"""flexarm.ident.load_record: reading a user's record, and refusing what cannot be read without guessing."""

import re

import numpy as np
import pytest
from scipy import io, signal

from flexarm.ident import Record, load_record, min_samples

DT = 1e-3


def _channels(n=600, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    u = rng.standard_normal(n)
    y = signal.lfilter([0, 0.2], [1, -0.8], u)
    return t, u, y


def _write_csv(path, t, u, y, *, header="t [s],torque [N m],tip [m]", sep=","):
    lines = [header] if header else []
    lines += [sep.join(repr(float(v)) for v in row) for row in zip(t, u, y, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_csv_with_header_reads_exactly_by_name_and_by_index(tmp_path):
    t, u, y = _channels()
    f = _write_csv(tmp_path / "arm.csv", t, u, y)
    rec = load_record(f, input="torque", output="tip [m]", time="t")
    np.testing.assert_array_equal(rec.u, u)
    np.testing.assert_array_equal(rec.y, y)
    assert rec.dt == pytest.approx(DT, rel=1e-12)
    assert rec.names == ("torque", "tip") and rec.units == ("N m", "m") and rec.source == "arm.csv"
    by_index = load_record(f, input=1, output=2, time=0)
    np.testing.assert_array_equal(by_index.u, u)
    assert not rec.u.flags.writeable


def test_csv_without_header_semicolons_and_dat_whitespace(tmp_path):
    t, u, y = _channels()
    f = _write_csv(tmp_path / "raw.csv", t, u, y, header=None, sep=";")
    rec = load_record(f, input=1, output=2, dt=DT)
    np.testing.assert_array_equal(rec.y, y)
    assert rec.names == ("column 1", "column 2")
    d = tmp_path / "bench.dat"
    d.write_text(
        "% a benchmark file\n"
        + "\n".join(
            f"  {a!r}\t {b!r}  {c!r}" for a, b, c in zip(t.tolist(), u.tolist(), y.tolist(), strict=True)
        )
    )
    rec = load_record(d, input=1, output=[2, 1], time=0)
    np.testing.assert_array_equal(rec.y[:, 0], y)
    np.testing.assert_array_equal(rec.output(1), u)
    with pytest.raises(ValueError, match="no header line, so choose its columns by index"):
        load_record(d, input="u", output=2, dt=DT)


def test_npz_and_mat_by_name_and_by_column(tmp_path):
    t, u, y = _channels()
    np.savez(tmp_path / "r.npz", torque=u, tip=y)
    rec = load_record(tmp_path / "r.npz", input="torque", output="tip", dt=DT)
    np.testing.assert_array_equal(rec.y, y)
    io.savemat(tmp_path / "r.mat", {"data": np.column_stack([t, u, y])})
    rec = load_record(tmp_path / "r.mat", input=1, output=2, time=0)
    np.testing.assert_array_equal(rec.u, u)
    assert rec.dt == pytest.approx(DT, rel=1e-12)
    io.savemat(tmp_path / "v.mat", {"u": u[:, None], "y": y[None, :]})  # MATLAB column and row vectors
    np.testing.assert_array_equal(load_record(tmp_path / "v.mat", input="u", output="y", dt=DT).y, y)
    with pytest.raises(ValueError, match=r"r.mat has no variable 'torque'; it holds \['data'\]"):
        load_record(tmp_path / "r.mat", input="torque", output=2, dt=DT)


def test_npz_object_array_and_mat_v73_are_refused(tmp_path):
    np.savez(tmp_path / "o.npz", u=np.array([1, "a"], dtype=object))
    with pytest.raises(ValueError, match="o.npz holds an object array, which needs pickle"):
        load_record(tmp_path / "o.npz", input="u", output="u", dt=DT)
    f = tmp_path / "new.mat"  # the v7.3 header: text, then version 0x0200 at byte 124
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".ljust(116) + b"\0" * 8
    f.write_bytes(head + b"\x00\x02IM" + b"\0" * 512)
    with pytest.raises(ValueError, match=r"new.mat is a MATLAB v7.3 \(HDF5\) file"):
        load_record(f, input="u", output="y", dt=DT)


@pytest.mark.parametrize(
    ("cell", "line", "what"),
    [
        ("", 7, "an empty cell"),
        ("nan", 7, "'nan', not a finite number"),
        ("1.2.3", 7, "'1.2.3', not a finite"),
    ],
)
def test_bad_cells_are_refused_naming_file_line_and_column(tmp_path, cell, line, what):
    t, u, y = _channels(20)
    f = _write_csv(tmp_path / "bad.csv", t, u, y)
    lines = f.read_text().splitlines()
    parts = lines[line - 1].split(",")
    parts[2] = cell
    lines[line - 1] = ",".join(parts)
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=re.escape(f"bad.csv, line {line}, column 'tip [m]': {what}")):
        load_record(f, input=1, output=2, time=0)


def test_a_blank_line_is_not_dropped(tmp_path):
    t, u, y = _channels(20)
    f = _write_csv(tmp_path / "gap.csv", t, u, y)
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:5] + [""] + lines[5:]) + "\n")
    with pytest.raises(ValueError, match="gap.csv, line 6, column .*: an empty cell"):
        load_record(f, input=1, output=2, time=0)


def test_time_column_must_increase_and_be_uniform_within_the_tolerance(tmp_path):
    t, u, y = _channels(50)
    back = t.copy()
    back[10] = back[9]
    f = _write_csv(tmp_path / "back.csv", back, u, y)
    with pytest.raises(ValueError, match=r"back.csv, line 12, column 't': time .* does not increase"):
        load_record(f, input=1, output=2, time=0)
    lost = np.delete(t, 20)  # one sample lost: one step of 2 dt
    f = _write_csv(tmp_path / "lost.csv", lost, u[:-1], y[:-1])
    with pytest.raises(ValueError, match=r"lost.csv, line 22, .*time_tolerance = 0.01"):
        load_record(f, input=1, output=2, time=0)
    jitter = t + np.random.default_rng(1).uniform(-1e-6, 1e-6, len(t))  # 0.1 % of dt
    f = _write_csv(tmp_path / "jitter.csv", jitter, u, y)
    assert load_record(f, input=1, output=2, time=0).dt == pytest.approx(DT, rel=1e-4)
    with pytest.raises(ValueError, match="time_tolerance = 0.0001"):
        load_record(f, input=1, output=2, time=0, time_tolerance=1e-4)


def test_missing_columns_and_arguments_are_refused(tmp_path):
    t, u, y = _channels(50)
    f = _write_csv(tmp_path / "a.csv", t, u, y)
    with pytest.raises(ValueError, match=r"output='hub': a.csv has no column 'hub'; its columns are"):
        load_record(f, input="torque", output="hub", time="t")
    with pytest.raises(ValueError, match=r"input=3: a.csv has 3 columns, so an index must be in \[0, 2\]"):
        load_record(f, input=3, output=2, time=0)
    with pytest.raises(ValueError, match="give exactly one of time"):
        load_record(f, input=1, output=2)
    with pytest.raises(ValueError, match="give exactly one of time"):
        load_record(f, input=1, output=2, time=0, dt=DT)
    with pytest.raises(ValueError, match="path must end in one of"):
        load_record(
            tmp_path / "a.csv.bak" if (tmp_path / "a.csv.bak").write_text("1") else None,
            input=0,
            output=0,
            dt=DT,
        )


def test_too_short_for_the_order(tmp_path):
    t, u, y = _channels(100)
    f = _write_csv(tmp_path / "short.csv", t, u, y)
    assert min_samples(4) == 42 and min_samples(8) == 66
    with pytest.raises(
        ValueError,
        match=r"the record \(short.csv\) holds 100 samples, too short for order 30: "
        r"it needs at least 242",
    ):
        load_record(f, input=1, output=2, time=0, order=30)
    rec = load_record(f, input=1, output=2, time=0, order=8)
    with pytest.raises(ValueError, match="the validation part .* holds 34 samples, too short for order 8"):
        rec.split(0.66, order=8)


def test_split_detrend_decimate():
    t, u, y = _channels(4000)
    rec = Record(u=u + 3.0 + 2.0 * t, y=y - 1.0, dt=DT, names=("u", "y"), units=("N m", "m"))
    a, b = rec.split(0.25)
    assert len(a) == 1000 and len(b) == 3000
    np.testing.assert_array_equal(np.concatenate([a.u, b.u]), rec.u)
    d = rec.detrend()
    np.testing.assert_allclose(d.u, signal.detrend(u), atol=1e-12)  # the trend removed, nothing else
    # decimation: a tone below the new Nyquist passes unchanged, one above it is filtered, not folded
    n = 20000
    tt = np.arange(n) * DT
    low, high = np.sin(2 * np.pi * 20 * tt), np.sin(2 * np.pi * 180 * tt)  # new Nyquist: 100 Hz at q = 5
    rec = Record(u=low, y=high, dt=DT, names=("low", "high"), units=("", ""))
    q = rec.decimate(5)
    assert q.dt == pytest.approx(5 * DT) and len(q) == n // 5
    mid = slice(200, -200)
    np.testing.assert_allclose(q.u[mid], low[::5][mid], atol=2e-3)
    assert np.std(q.y[mid]) < 1e-3 * np.std(high[::5])  # the 180 Hz tone would fold onto 20 Hz
    assert rec.decimate(50).dt == pytest.approx(50 * DT)  # 50 = 10 x 5, in steps
    with pytest.raises(ValueError, match="q must factor into steps of at most 13"):
        rec.decimate(17)


def test_record_refuses_bad_fields():
    with pytest.raises(ValueError, match="u must be finite, got nan at sample 2"):
        Record(u=[0, 1, np.nan], y=[0, 1, 2], dt=DT, names=("u", "y"), units=("", ""))
    with pytest.raises(ValueError, match="names must hold 2 str"):
        Record(u=[0, 1, 2], y=[0, 1, 2], dt=DT, names=("u",), units=("", ""))
    with pytest.raises(ValueError, match=r"dt must be finite and in \(0, inf\)"):
        Record(u=[0, 1, 2], y=[0, 1, 2], dt=0.0, names=("u", "y"), units=("", ""))


def _multisine_file(path, seed, dt=1e-3):
    """A one-output record of a linear two-mode system (4 and 17 Hz, damping 0.1) driven by
    3 realisations of 4 periods of an odd multisine (1024 samples a period), 40 dB noise."""
    import control

    from flexarm import ident

    poles = []
    for f in (4.0, 17.0):
        w = 2 * np.pi * f
        poles.append(complex(-0.1 * w, w * np.sqrt(1 - 0.01)))
    sysc = control.ss(control.zpk([], poles + [np.conj(p) for p in poles], 1.0))
    sysd = control.c2d(sysc / abs(control.evalfr(sysc, 0)), dt)
    u = np.concatenate([np.tile(ident.odd_multisine(1024, dt, 40.0, 0.3, f_min_hz=0.5, seed=seed + k)[0], 4)
                        for k in range(3)])
    y0 = 1e-2 * ident.free_run(sysd, u)
    y = y0 + 0.01 * np.std(y0) * np.random.default_rng(seed + 100).standard_normal(len(u))
    np.savetxt(path, np.column_stack([np.arange(len(u)) * dt, u, y]), delimiter=",",
               fmt=["%.4f", "%.6g", "%.6g"], header="time [s],torque [N m],tip [m]", comments="")


@pytest.mark.slow
def test_notebook_12_runs_on_a_one_output_multisine_record_with_a_second_file(tmp_path):
    """Notebook 12 on a record it has never seen: one output (no controllers: it says which
    sensors they need), a second file to validate on, and a multisine input, whose
    nonlinearity check runs and finds the linear system linear."""
    import json

    from flexarm import workbook

    _multisine_file(tmp_path / "est.csv", 0)
    _multisine_file(tmp_path / "val.csv", 10)
    nb = next(n for n in workbook.discover() if n.number == "12")
    params = {"record_path": str(tmp_path / "est.csv"), "validation_path": str(tmp_path / "val.csv"),
              "output_columns": ["tip"], "orders": [2, 4, 6, 8], "multisine_transient": 2}
    run = workbook.run_notebook(nb, params, root=tmp_path)
    out = json.loads(run.notebook.read_text())
    text = "".join("".join(o.get("text", "")) for c in out["cells"] for o in c.get("outputs", []))
    assert "nonlinearity check on a multisine of 1024 samples a period, 3 realisations of 4 periods" in text
    assert "within 3 dB of the noise" in text
    assert "notebook 10's controllers need the outputs ['hub_angle', 'tip_deflection']" in text
    results = json.loads((run.outputs / "nb12_your_own_arm.json").read_text())
    assert results["outputs"] == ["tip"] and results["controllers"] == {}
    assert abs(results["nonlinearity_db"]["tip"]["distortion above noise (dB)"]) < 3.0
    assert results["fit_percent"]["tip"]["fit, estimated start (%)"] > 97.0  # the 40 dB ceiling: 99
