import json

import pytest

pa = pytest.importorskip("pyarrow")
pd = pytest.importorskip("pandas")

from mimic.errors import UsageError  # noqa: E402
from mimic.sweep import dataset  # noqa: E402

SCHEMA = dataset.schema(["KMC"], ["pp"])


def rows(start, stop):
    n = stop - start
    return {"run": list(range(start, stop)), "KMC": [float(i) for i in range(start, stop)], "pp": [0.5] * n,
            "ok": [True] * n, "steps": [10] * n, "rejected": [1] * n, "events": [0] * n, "message": [""] * n}


def test_parts_read_back_as_one_table_sorted_by_run(tmp_path):
    dataset.prepare(tmp_path, {"x": 1}, resume=False, overwrite=False)
    dataset.write_part(tmp_path, 1, rows(3, 6), SCHEMA)
    dataset.write_part(tmp_path, 0, rows(0, 3), SCHEMA)
    frame = dataset.read(tmp_path)
    assert frame["run"].tolist() == list(range(6))
    assert list(frame.columns) == ["run", "KMC", "pp", "ok", "steps", "rejected", "events", "message"]
    assert str(frame["ok"].dtype) == "bool" and str(frame["steps"].dtype) == "int64"
    assert pd.read_parquet(tmp_path)["run"].sort_values().tolist() == list(range(6))  # the folder is a dataset
    assert dataset.read(tmp_path, lazy=True).compute()["run"].sort_values().tolist() == list(range(6))


def test_a_part_written_twice_is_one_file_and_no_temporary_file_is_left(tmp_path):
    dataset.write_part(tmp_path, 0, rows(0, 3), SCHEMA)
    dataset.write_part(tmp_path, 0, rows(0, 3), SCHEMA)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["part-000000.parquet"]


def test_done_chunks_are_the_parts_with_the_expected_row_count(tmp_path):
    dataset.write_part(tmp_path, 0, rows(0, 3), SCHEMA)
    dataset.write_part(tmp_path, 2, rows(6, 7), SCHEMA)
    (tmp_path / ".part-000001.parquet.x.tmp").write_bytes(b"half a file")
    assert dataset.done_chunks(tmp_path, {0: 3, 1: 3, 2: 2}) == {0}


def test_a_folder_holding_parts_needs_resume_or_overwrite_and_resume_needs_the_same_sweep(tmp_path):
    dataset.prepare(tmp_path, {"specs": ["A=1"], "chunk": 4}, resume=False, overwrite=False)
    dataset.write_part(tmp_path, 0, rows(0, 3), SCHEMA)
    with pytest.raises(UsageError, match="--resume"):
        dataset.prepare(tmp_path, {"specs": ["A=1"], "chunk": 4}, resume=False, overwrite=False)
    with pytest.raises(UsageError, match="another sweep \\(specs differ\\)"):
        dataset.prepare(tmp_path, {"specs": ["A=2"], "chunk": 4}, resume=True, overwrite=False)
    kept = dataset.prepare(tmp_path, {"specs": ["A=1"], "chunk": None}, resume=True, overwrite=False)
    assert kept["chunk"] == 4  # a resumed sweep keeps its chunks
    dataset.prepare(tmp_path, {"specs": ["A=2"], "chunk": 8}, resume=False, overwrite=True)
    assert not list(tmp_path.glob("part-*")) and json.loads((tmp_path / "_sweep.json").read_text())["chunk"] == 8


def test_a_file_in_place_of_the_folder_is_a_usage_error(tmp_path):
    (tmp_path / "r.parquet").write_text("x")
    with pytest.raises(UsageError, match="not a folder"):
        dataset.prepare(tmp_path / "r.parquet", {}, resume=False, overwrite=False)


@pytest.mark.parametrize("text, words", [
    ("not json", "is not JSON"), ("[]", "holds list"), ("null", "holds null"), ('{"chunk": 0}', "chunk = 0"),
    ('{"chunk": "x"}', 'chunk = "x"'), ('{"chunk": -1}', "chunk = -1"), ('{"chunk": 2.5}', "chunk = 2.5"),
    ('{"chunk": true}', "chunk = true"), ('{"total": 3}', "chunk = null"), ('{"chunk": 4, "total": -1}', "total = -1"),
])
def test_a_damaged_manifest_is_refused_in_words(tmp_path, text, words):
    # Issue 27: these were tracebacks, and "chunk": -1 reported "10 runs (0 failed)" with 0 rows.
    (tmp_path / dataset.MANIFEST).write_text(text)
    with pytest.raises(UsageError) as info:
        dataset.prepare(tmp_path, {"specs": ["A=1"], "chunk": 4}, resume=True, overwrite=False)
    message = str(info.value)
    assert message.startswith("not a mimic sweep manifest: ") and words in message
    assert message.endswith("delete it or choose another -o")


def test_a_damaged_part_is_made_again_on_resume(tmp_path):
    dataset.write_part(tmp_path, 0, rows(0, 3), SCHEMA)
    (tmp_path / "part-000001.parquet").write_bytes(b"not parquet")
    assert dataset.done_chunks(tmp_path, {0: 3, 1: 3}) == {0}
