"""Measured records: parsing, validation diagnostics (file, line, column), round trip."""

import numpy as np
import pytest

from mimic.errors import DeckError
from mimic.fit.data import MIN_SAMPLES, check_span, format_record, parse_record

KNOWN = ("T", "XD", "XP", "2DXD")


def csv(rows, header="T,XD"):
    return header + "\n" + "\n".join(rows) + "\n"


def good_rows(n=max(MIN_SAMPLES, 32), cols=1):
    return [",".join([f"{i * 1e-3:g}"] + [f"{np.sin(i * 0.1 + c):.6f}" for c in range(cols)]) for i in range(n)]


def only_diagnostic(text, known=KNOWN):
    with pytest.raises(DeckError) as info:
        parse_record(text, "m.csv", known)
    return info.value.diagnostics[0]


def test_round_trip_keeps_values_and_names():
    t = np.linspace(0, 0.1, 50)
    chans = {"XD": np.cos(t), "2DXD": -np.cos(t) * 3.5}
    rec = parse_record(format_record(t, chans), "m.csv", KNOWN)
    assert rec.names == ("XD", "2DXD")
    assert np.allclose(rec.t, t, rtol=1e-9)
    assert np.allclose(rec.channels["2DXD"], chans["2DXD"], rtol=1e-9)
    assert rec.sample_rate() == pytest.approx(49 / 0.1)


def test_unknown_column_names_file_line_column_and_suggests():
    d = only_diagnostic(csv(good_rows(), header="T,XDD"))
    assert (d.code, d.line, d.column, d.path) == ("data-unknown-column", 1, 3, "m.csv")
    assert "XD" in d.message and "did you mean" in d.message


def test_missing_time_column():
    d = only_diagnostic(csv(good_rows(), header="TIME,XD"), known=KNOWN + ("TIME",))
    assert d.code == "data-no-time"


def test_non_numeric_value_points_at_its_field():
    rows = good_rows()
    rows[4] = "0.004,abc"
    d = only_diagnostic(csv(rows))
    assert (d.code, d.line, d.column) == ("data-not-a-number", 6, 7)
    assert "'abc'" in d.message


def test_empty_and_nan_cells_are_missing_samples_counted_in_a_note():
    """Sensor dropouts: an empty cell or NaN is a missing sample of that channel (NaN in the
    record), the other channels' samples of the row are kept."""
    rows = good_rows(cols=2)
    rows[2] = "0.002,nan,0.5"
    rows[5] = "0.005,,0.5"
    rows[7] = "0.007,0.1,NaN"
    rec = parse_record(csv(rows, header="T,XD,XP"), "m.csv", KNOWN)
    assert rec.n_samples == len(rows)
    assert rec.missing() == {"XD": 2, "XP": 1}
    assert np.isnan(rec.channels["XD"][[2, 5]]).all() and rec.channels["XP"][2] == 0.5
    assert any("missing samples" in n and "XD 2" in n and "XP 1" in n for n in rec.notes)


def test_a_missing_time_or_a_channel_without_samples_is_an_error():
    rows = good_rows()
    rows[3] = "nan,0.25"
    d = only_diagnostic(csv(rows))
    assert (d.code, d.line) == ("data-not-finite", 5) and "column T" in d.message
    rows = [f"{i * 1e-3:g}," for i in range(20)]
    assert only_diagnostic(csv(rows)).code == "data-no-samples"


def test_rows_out_of_time_order_are_sorted_with_a_note():
    rows = good_rows()
    rows[9], rows[10] = rows[10], rows[9]
    rec = parse_record(csv(rows), "m.csv", KNOWN)
    assert np.all(np.diff(rec.t) > 0)
    assert np.allclose(rec.channels["XD"], parse_record(csv(good_rows()), "m.csv", KNOWN).channels["XD"])
    assert any("out of time order were sorted" in n and "line 12" in n for n in rec.notes)


def test_a_repeated_row_is_merged_and_two_values_at_one_time_name_both_lines():
    rows = good_rows()
    rec = parse_record(csv(rows + [rows[4]]), "m.csv", KNOWN)
    assert rec.n_samples == len(rows) and any("merged" in n for n in rec.notes)
    t, x = rows[4].split(",")
    d = only_diagnostic(csv(rows + [f"{t},{float(x) + 1.0}"]))
    assert d.code == "data-repeated-time"
    assert "line 6" in d.message and f"line {len(rows) + 2}" in d.message and "XD" in d.message


def test_too_few_samples():
    assert only_diagnostic(csv(good_rows(MIN_SAMPLES - 1))).code == "data-too-short"


def test_row_length_and_duplicate_column():
    rows = good_rows()
    rows[0] = "0,1,2"
    assert only_diagnostic(csv(rows)).code == "data-row-length"
    assert only_diagnostic(csv(good_rows(cols=2), header="T,XD,XD")).code == "data-duplicate-column"


def test_record_outside_the_run():
    rec = parse_record(csv(good_rows()), "m.csv", KNOWN)
    check_span(rec, 0.0, 1.0)
    with pytest.raises(DeckError) as info:
        check_span(rec, 0.0, 0.01)
    assert info.value.diagnostics[0].code == "data-outside-run"
    assert "FIN" in info.value.diagnostics[0].message


# --------------------------------------------------------------------------- issue 16


@pytest.mark.parametrize("value, words", [("6_000", "plain decimal"), ("\u0666", "ASCII digits"),
                                          ("0x10", "plain decimal"), ("1e400", "overflows"), ("inf", "not a finite")])
def test_only_plain_decimal_numbers_are_read(value, words):
    rows = good_rows()
    rows[4] = f"0.004,{value}"
    d = only_diagnostic(csv(rows))
    assert d.line == 6 and words in d.message


@pytest.mark.parametrize("sep", [";", "\t"])
def test_spreadsheet_dialects_are_read_with_the_values_of_the_plain_file(sep):
    plain = parse_record(csv(good_rows()), "m.csv", KNOWN)
    text = "\ufeff" + csv([r.replace(",", sep) for r in good_rows()], header=f'"T"{sep}"XD"')
    other = parse_record(text, "m.csv", KNOWN)
    assert other.names == ("XD",)
    assert np.array_equal(other.t, plain.t) and np.array_equal(other.channels["XD"], plain.channels["XD"])


def test_a_decimal_comma_is_refused_with_a_hint():
    rows = [r.replace(",", ";") for r in good_rows()]
    rows[3] = "0,003;1,5"
    d = only_diagnostic(csv(rows, header="T;XD"))
    assert d.line == 5 and "decimal comma" in d.message


def test_values_too_large_for_a_fit_are_refused_with_their_line():
    rows = good_rows()
    rows[7] = "0.007,1e300"
    d = only_diagnostic(csv(rows))
    assert (d.code, d.line) == ("data-too-large", 9)


def test_the_streaming_reader_reads_what_the_text_parser_reads(tmp_path):
    from mimic.fit import data

    t = np.arange(100_000) * 1e-4
    text = format_record(t, {"XD": np.sin(300 * t), "XP": np.cos(7 * t)})
    lines = text.splitlines(keepends=True)
    lines.insert(5000, "# a comment in the middle\n")
    lines.insert(70_000, "\n")
    path = tmp_path / "long.csv"
    path.write_text("".join(lines))
    messages = []
    old, data.PROGRESS_BYTES = data.PROGRESS_BYTES, 1 << 20
    try:
        record = data.read_record(path, KNOWN, progress=messages.append)
    finally:
        data.PROGRESS_BYTES = old
    assert record.n_samples == 100_000 and np.allclose(record.t, t, rtol=1e-9, atol=1e-12)
    assert messages and "reading" in messages[0]
    lines[80_000] = "8.0,1.0,6_000\n"
    path.write_text("".join(lines))
    with pytest.raises(DeckError) as info:
        data.read_record(path, KNOWN)
    assert info.value.diagnostics[0].line == 80_001


def test_a_long_record_is_decimated_to_the_band_its_channels_occupy():
    from mimic.fit.data import Record, decimate_for_fit

    rng = np.random.default_rng(3)
    t = np.arange(200_000) / 100_000.0  # 2 s at 100 kHz
    x = np.sin(2 * np.pi * 50 * t) + 0.2 * np.sin(2 * np.pi * 400 * t) + 1e-6 * rng.standard_normal(t.size)
    record = Record("long.csv", t, {"XD": x})
    thinned, info = decimate_for_fit(record)
    assert info is not None and info.factor >= 10 and info.kept_hz >= 4 * 400
    assert "decimated" in info.note() and str(info.factor) in info.note()
    kept = np.interp(thinned.t, t, x)
    assert np.max(np.abs(thinned.channels["XD"] - kept)[50:-50]) < 1e-3  # the 400 Hz line passes whole
    short = Record("short.csv", t[:5000], {"XD": x[:5000]})
    assert decimate_for_fit(short) == (short, None)
