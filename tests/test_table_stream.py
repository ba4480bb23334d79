"""The streamed table.bin (docs/performance.md): block by block, the same bytes as the
in-memory table, moved into place by the build, compared by sha256 in --check."""
from __future__ import annotations

import hashlib
import io
import json

import numpy as np
import pytest

from helpers import ALL_EXAMPLES

from ahcgen import tables


@pytest.fixture(scope="module")
def scara4(built):
    return built("scara4")[0]


def test_blocks_of_any_size_give_the_same_bytes(scara4, monkeypatch):
    whole = tables.table_bytes(scara4, tables.evaluate_table(scara4))
    R = tables.table_layout(scara4).row_doubles
    for ticks in (1, 7, 333):  # blocks of 1, 7 and 333 ticks (the last one shorter)
        monkeypatch.setattr(tables, "CHUNK_BYTES", 8 * R * ticks)
        assert tables.chunk_ticks(R) == ticks
        out = io.BytesIO()
        sha, size = tables.write_table(scara4, out)
        assert out.getvalue() == whole
        assert (sha, size) == (hashlib.sha256(whole).hexdigest(), len(whole))


def test_build_files_read_the_table_only_when_asked(scara4):
    files = scara4.files
    table = scara4.table
    assert table is not None and "table.bin" in files and len(files) == len(list(files))
    assert "table.bin" not in files.in_memory()
    data = files["table.bin"]
    assert data == tables.table_bytes(scara4) and len(data) == table.size
    manifest = json.loads(files["manifest.json"])
    assert manifest["files"]["table.bin"] == table.sha256 == hashlib.sha256(data).hexdigest()


def test_cli_build_moves_the_table_into_place_and_check_compares_its_hash(tmp_path):
    from ahcgen.build import build_file

    out = tmp_path / "out"
    result, diff = build_file(ALL_EXAMPLES["planar3"], out)
    assert diff == []
    target = out / "planar3"
    data = (target / "table.bin").read_bytes()
    assert not result.table.temporary and result.table.path == target / "table.bin"
    assert json.loads((target / "manifest.json").read_text())["files"]["table.bin"] == \
        hashlib.sha256(data).hexdigest()
    assert not [p for p in out.iterdir() if p.name != "planar3"]  # no temporary left behind
    assert build_file(ALL_EXAMPLES["planar3"], out, check=True)[1] == []
    (target / "table.bin").write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    diff = build_file(ALL_EXAMPLES["planar3"], out, check=True)[1]
    assert diff == [f"--- {target / 'table.bin'}: binary content differs\n"]


def test_temporary_table_is_removed_with_the_build(tmp_path):
    import gc

    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    b = build(load_robot(ALL_EXAMPLES["planar3"]), table_dir=tmp_path)
    path = b.table.path
    assert path.parent == tmp_path and path.is_file()
    del b
    gc.collect()
    assert not path.exists()


def test_non_finite_rows_are_reported_across_blocks(scara4, monkeypatch):
    """The first bad tick and the count over all blocks, as the in-memory evaluation did."""
    R = tables.table_layout(scara4).row_doubles
    monkeypatch.setattr(tables, "CHUNK_BYTES", 8 * R * 5)
    real = tables._RowEvaluator.block

    def poisoned(self, k0, k1):
        rows = real(self, k0, k1)
        for k in range(k0, k1):
            if k in (12, 13, 40):
                rows[k - k0, -1] = np.nan
        return rows

    monkeypatch.setattr(tables._RowEvaluator, "block", poisoned)
    with pytest.raises(Exception, match=r"at t = 0\.012 s \(tick 12 of \d+\): W2 not finite there "
                                         r"\(3 ticks affected\)"):
        tables.write_table(scara4, io.BytesIO())
