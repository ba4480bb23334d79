"""Off-line tables of the desired-compensation controller (3.11)-(3.13): ahcgen.tables,
the generated Python reader tablefile.py and the C loader c/<name>_table.[ch]."""
from __future__ import annotations

import importlib
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from helpers import EXAMPLES

from ahcgen import tables
from ahcgen.codegen.render import render, write_atomically
from ahcgen.errors import InputError

# status codes of templates/c/common.h.jinja
OK, ERR_NULL, ERR_TICK_RANGE, ERR_IO, ERR_FORMAT, ERR_MISMATCH, ERR_CHECKSUM, ERR_TRUNCATED, ERR_BUFFER = \
    0, 1, 3, 4, 5, 6, 7, 8, 9
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]
GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc not found")


def common_h(build) -> bytes:
    return build.files[f"c/{build.spec.name}_common.h"]


def write_package(build, target: Path):
    """The build's files plus the table files (and the common C header) -> (pkg, tablefile)."""
    from ahcgen import load

    files = dict(build.files)
    files.update(tables.table_files(build))
    files[f"c/{build.spec.name}_common.h"] = common_h(build)
    write_atomically(files, target)
    pkg = load(target)
    return pkg, importlib.import_module(pkg.__name__ + ".tablefile")


DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "@name@_table.h"

/* usage: driver TABLE [k ...]: prints the status of each call and the rows asked for */
int main(int argc, char **argv)
{
    size_t bytes = 0;
    @name@_table tab;
    const double *row = NULL;
    double *buf;
    int st, i, j;

    if (argc < 2) return 2;
    st = @name@_table_bytes(argv[1], &bytes);
    printf("bytes %d %lu\n", st, (unsigned long)bytes);
    buf = (double *)malloc(@NAME@_TABLE_DATA_BYTES);
    if (buf == NULL) return 2;
    st = @name@_table_load(argv[1], buf, @NAME@_TABLE_DATA_BYTES - 1, &tab);
    printf("small %d\n", st);
    st = @name@_table_load(argv[1], buf, @NAME@_TABLE_DATA_BYTES, &tab);
    printf("load %d %ld %.17g\n", st, tab.n_ticks, tab.dt);
    for (i = 2; i < argc; ++i) {
        long k = strtol(argv[i], NULL, 10);
        st = @name@_table_row(&tab, k, &row);
        printf("row %ld %d", k, st);
        if (st == 0)
            for (j = 0; j < @NAME@_TABLE_ROW_DOUBLES; ++j) printf(" %.17g", row[j]);
        printf("\n");
    }
    printf("null %d %d\n", @name@_table_row(NULL, 0, &row), @name@_table_load(NULL, buf, 8, &tab));
    free(buf);
    return 0;
}
"""


class Robot:
    """One example built with its table, plus the C test driver compiled against it."""

    def __init__(self, build, root: Path):
        self.build = build
        self.name = build.spec.name
        self.dir = root / self.name
        self.pkg, self.tf = write_package(build, self.dir)
        self.table_path = self.dir / "table.bin"
        self.data = self.table_path.read_bytes()
        self.driver = None
        if GCC:
            cdir = self.dir / "c"
            src = root / f"driver_{self.name}.c"
            src.write_text(DRIVER.replace("@name@", self.name).replace("@NAME@", self.name.upper()))
            self.driver = root / f"driver_{self.name}"
            subprocess.run([GCC, *STRICT, "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                            "-I", str(cdir), str(src), str(cdir / f"{self.name}_table.c"), "-o",
                            str(self.driver)], check=True, capture_output=True, text=True)

    def c(self, path, *ticks):
        """Run the driver: {'bytes': [status, n], 'small': [status], 'load': [...], 'rows': {k: ...}}."""
        r = subprocess.run([str(self.driver), str(path), *map(str, ticks)], capture_output=True, text=True,
                           env={"ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0", "PATH": "/usr/bin:/bin"})
        assert r.returncode == 0, r.stdout + r.stderr
        assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr, r.stderr
        out = {"rows": {}}
        for line in r.stdout.splitlines():
            key, *vals = line.split()
            if key == "row":
                out["rows"][int(vals[0])] = (int(vals[1]), np.array([float(v) for v in vals[2:]]))
            else:
                out[key] = [float(v) if "." in v or "e" in v else int(v) for v in vals]
        return out


@pytest.fixture(scope="module")
def robot(built, tmp_path_factory):
    root = tmp_path_factory.mktemp("tables")
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = Robot(built(name)[0], root)
        return cache[name]

    return get


def rebuilt(tmp_path, name, old, new):
    """Build an edited copy of an example (same robot name) and return its table bytes."""
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    text = EXAMPLES[name].read_text()
    assert old in text
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(old, new))
    return tables.table_files(build(load_robot(path)))["table.bin"]


# ---- the format ------------------------------------------------------------------------------

def test_header_layout_is_the_documented_one():
    assert tables.HEADER_OFFSETS == {"magic": 0, "version": 8, "header_size": 12, "robot": 16,
                                     "input_sha256": 48, "n": 80, "m": 84, "p1": 88, "p2": 92,
                                     "dt": 96, "n_ticks": 104, "row_doubles": 112}
    assert tables.HEADER.size == 120 and tables.HEADER_SIZE == 128 and tables.TRAILER_SIZE == 8
    for field, offset in tables.HEADER_OFFSETS.items():
        assert f"{offset:>6}" in tables.__doc__ and field in tables.__doc__


def test_crc_table_is_zlibs():
    table = tables.crc32_table()
    data = bytes(range(256)) * 3 + b"ahcgen"
    crc = 0xFFFFFFFF
    for b in data:
        crc = table[(crc ^ b) & 0xFF] ^ (crc >> 8)
    assert crc ^ 0xFFFFFFFF == zlib.crc32(data)


@pytest.mark.parametrize("name", ["planar3", "scara4"])
def test_file_structure(robot, name):
    r = robot(name)
    b, data = r.build, r.data
    n, m, p1, p2 = tables._dims(b)
    N = b.spec.trajectory.n_ticks
    # each row of W1, W2 stored from its first column that is not zero, rounded down to a
    # multiple of 4 (docs/performance.md, "Skyline table rows"), read off the model's own
    # regressor functions along the trajectory
    model = r.pkg.model
    ticks = np.linspace(0, N - 1, 40).astype(int)
    stored = 0
    for w in (model.w1, model.w2):
        W = np.array([np.atleast_2d(w(*(lambda d: (d[0], d[1], d[1], d[2]))(model.desired(k * b.spec.trajectory.dt))))
                      for k in ticks])
        for row in np.abs(W).max(axis=0):
            first = int(np.argmax(row != 0)) if row.any() else row.size
            stored += row.size - (first - first % 4 if first < row.size else row.size)
    R = 3 * m + (n - m) + stored
    assert R < 3 * m + (n - m) + (n - m) * p1 + m * p2 or name == "planar3"  # a staircase: fewer than the whole blocks
    assert len(data) == 128 + 8 * N * R + 8
    h = dict(zip([f for f, _ in tables.HEADER_FIELDS], tables.HEADER.unpack_from(data)))
    assert h["magic"] == b"AHCGTBL\0" and h["version"] == 2 and h["header_size"] == 128
    assert h["robot"] == name.encode().ljust(32, b"\0")
    assert h["input_sha256"] == bytes.fromhex(b.spec.input_hash)
    assert (h["n"], h["m"], h["p1"], h["p2"], h["n_ticks"], h["row_doubles"]) == (n, m, p1, p2, N, R)
    assert h["dt"] == b.spec.trajectory.dt
    assert data[120:128] == bytes(8)
    assert data[-4:] == b"TEND"
    assert struct.unpack("<I", data[-8:-4])[0] == zlib.crc32(data[:-8])


def test_same_input_gives_identical_bytes(robot):
    r = robot("scara4")
    a, b = tables.evaluate_table(r.build), tables.evaluate_table(r.build)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert tables.table_files(r.build) == tables.table_files(r.build)
    assert tables.table_bytes(r.build) == r.data


# ---- contents --------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["planar3", "scara4"])
def test_rows_equal_the_model_functions(robot, name):
    r = robot(name)
    model, tab = r.pkg.model, r.tf.load_table()
    N = r.build.spec.trajectory.n_ticks
    assert tab.n_ticks == N == len(tab) and tab.dt == r.build.spec.trajectory.dt
    assert np.array_equal(tab.t, np.arange(N) * tab.dt)
    rng = np.random.default_rng(3)
    ticks = [0, 1, N - 1, *rng.integers(0, N, 25)]
    for k in ticks:
        t = k * tab.dt
        q2d, dq2d, ddq2d, lam_d = model.desired(t)
        got = tab.row(k)
        want = (q2d, dq2d, ddq2d, lam_d, model.w1(q2d, dq2d, dq2d, ddq2d), model.w2(q2d, dq2d, dq2d, ddq2d))
        for g, w in zip(got, want):
            w = np.asarray(w, dtype=float)
            assert g.shape == w.shape
            assert np.abs(g - w).max() <= 1e-12 * max(1.0, np.abs(w).max())
        assert np.array_equal(tab.q2d[k], got[0]) and np.array_equal(tab.W2[k], got[5])
        # Wd = [E(q2d)' W1, W2]
        E = model.E(q2d)
        wd = np.hstack([E.T @ want[4], want[5]])
        assert tab.Wd.shape == (N, model.N_INDEPENDENT, model.N_THETA1 + model.N_THETA2)
        assert np.abs(tab.Wd[k] - wd).max() <= 1e-12 * max(1.0, np.abs(wd).max())
    assert not tab.q2d.flags.writeable  # views into the read-only mapping


def test_row_refuses_ticks_outside_the_table(robot):
    r = robot("planar3")
    tab = r.tf.load_table(r.table_path)
    N = tab.n_ticks
    for k in (-1, N, N + 1, -N):
        with pytest.raises(r.tf.TableError, match=rf"tick {k} outside the table \[0, {N}\)") as ei:
            tab.row(k)
        assert isinstance(ei.value, IndexError) and isinstance(ei.value, ValueError)
    with pytest.raises(TypeError, match="tick must be an integer, got float"):
        tab.row(1.5)
    tab.row(np.int64(N - 1))


def test_reader_needs_no_ahcgen(robot):
    r = robot("planar3")
    code = ("import sys; sys.modules['ahcgen'] = None; sys.path.insert(0, sys.argv[1]);"
            "import planar3.tablefile as tf; t = tf.load_table(); print(t.n_ticks, t.Wd.shape)")
    out = subprocess.run([sys.executable, "-c", code, str(r.dir.parent)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == str(r.build.spec.trajectory.n_ticks)


def test_trajectory_outside_the_constraint_region_is_a_clear_input_error(tmp_path):
    with pytest.raises(InputError) as ei:
        rebuilt(tmp_path, "planar3", 'q1: "0.6 + 0.2*sin(0.5*t) + 0.05*sin(1.3*t)"', 'q1: "0.6 + 0.08*t"')
    e = ei.value
    assert e.file.endswith("planar3.yaml") and e.key == "trajectory"
    assert "t = 5.509 s" in str(e) and "valid region" in str(e)


def test_robot_name_too_long_for_the_format(tmp_path):
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    path = tmp_path / "long.yaml"
    path.write_text(EXAMPLES["scara4"].read_text().replace("name: scara4", "name: " + "s" * 33))
    with pytest.raises(InputError, match="longer than 32"):
        tables.table_files(build(load_robot(path)))


# ---- the C loader on the valid table -----------------------------------------------------------

@needs_gcc
@pytest.mark.parametrize("name", ["planar3", "scara4"])
def test_c_loader_compiles_strictly_and_reads_the_same_numbers(robot, name, tmp_path):
    r = robot(name)
    for src in (f"{name}_table.c",):
        subprocess.run([GCC, *STRICT, "-c", str(r.dir / "c" / src), "-o", str(tmp_path / "t.o")],
                       check=True, capture_output=True, text=True)
    tab = r.tf.load_table(r.table_path)
    N = tab.n_ticks
    ticks = [0, 1, 17, N // 2, N - 1, -1, N, N + 5]
    out = r.c(r.table_path, *ticks)
    assert out["bytes"] == [OK, tab.rows.nbytes]
    assert out["small"] == [ERR_BUFFER]
    assert out["load"][:2] == [OK, N] and out["load"][2] == tab.dt
    for k in ticks:
        status, values = out["rows"][k]
        if 0 <= k < N:
            assert status == OK
            assert np.abs(values - tab.rows[k]).max() <= 1e-15 * max(1.0, np.abs(tab.rows[k]).max())
        else:
            assert status == ERR_TICK_RANGE
    assert out["null"] == [ERR_NULL, ERR_NULL]


# ---- refused tables: Python reader and C loader ------------------------------------------------

def flip(data: bytes, byte: int, bit: int = 0) -> bytes:
    b = bytearray(data)
    b[byte] ^= 1 << bit
    return bytes(b)


def with_crc(data: bytes) -> bytes:
    """Re-seal the trailer so that only the intended defect remains."""
    return data[:-8] + struct.pack("<I", zlib.crc32(data[:-8])) + data[-4:]


def patched(data: bytes, offset: int, raw: bytes) -> bytes:
    return with_crc(data[:offset] + raw + data[offset + len(raw):])


def bad_tables(data: bytes):
    """(label, bytes, python message regex, C status of _table_bytes, C status of _table_load)."""
    size = len(data)
    trunc = "truncated"
    yield "empty", b"", trunc, ERR_TRUNCATED, ERR_TRUNCATED
    yield "cut in the magic", data[:5], trunc, ERR_TRUNCATED, ERR_TRUNCATED
    yield "cut in the header", data[:100], trunc, ERR_TRUNCATED, ERR_TRUNCATED
    yield "header only", data[:128], trunc, OK, ERR_TRUNCATED
    yield "cut in the data", data[:128 + 8 * 1000 + 3], trunc, OK, ERR_TRUNCATED
    yield "cut before the trailer", data[:size - 8], trunc, OK, ERR_TRUNCATED
    yield "cut in the trailer", data[:size - 3], trunc, OK, ERR_TRUNCATED
    yield "trailing bytes", data + b"\0", "trailing data", OK, ERR_FORMAT
    yield "bit flipped in the data", flip(data, 128 + 8 * 500 + 6, 3), "checksum mismatch", OK, ERR_CHECKSUM
    yield "bit flipped in the last row", flip(data, size - 9, 7), "checksum mismatch", OK, ERR_CHECKSUM
    yield "bit flipped in the header padding", flip(data, 124, 1), "checksum mismatch", OK, ERR_CHECKSUM
    # the C loader checks the identity before reading the data; Python checks the CRC first
    yield "bit flipped in dt", flip(data, 96, 0), "checksum mismatch", ERR_MISMATCH, ERR_MISMATCH
    yield "bit flipped in the crc", flip(data, size - 6, 2), "checksum mismatch", OK, ERR_CHECKSUM
    yield "wrong magic", b"XHCGTBL\0" + data[8:], "not an ahcgen table file", ERR_FORMAT, ERR_FORMAT
    yield "not a table", b"hello world\n" * 20, "not an ahcgen table file", ERR_FORMAT, ERR_FORMAT
    yield "version 1", patched(data, 8, struct.pack("<I", 1)), "format version 1", ERR_FORMAT, ERR_FORMAT  # whole W blocks
    yield "version 3", patched(data, 8, struct.pack("<I", 3)), "format version 3", ERR_FORMAT, ERR_FORMAT
    yield "header size 64", patched(data, 12, struct.pack("<I", 64)), "header size 64", ERR_FORMAT, ERR_FORMAT
    yield "wrong end magic", data[:-4] + b"TENX", "no end marker", OK, ERR_FORMAT
    yield "other robot name", patched(data, 16, b"planar4"), "belongs to robot 'planar4'", ERR_MISMATCH, ERR_MISMATCH
    yield "other hash", with_crc(flip(data, 48, 0)), "another robot.yaml or trajectory", ERR_MISMATCH, ERR_MISMATCH
    yield "huge n_ticks", patched(data, 104, struct.pack("<Q", 1 << 60)), "truncated", ERR_MISMATCH, ERR_MISMATCH
    yield "zero n_ticks", patched(data, 104, struct.pack("<Q", 0)), "trailing data", ERR_MISMATCH, ERR_MISMATCH
    yield "other p1", patched(data, 88, struct.pack("<I", 99)), "dimension p1 = 99", ERR_MISMATCH, ERR_MISMATCH


def assert_refused(r, path, message, c_bytes, c_load):
    with pytest.raises(r.tf.TableError, match=message) as ei:
        r.tf.load_table(path)
    assert str(path) in str(ei.value) and "\n" not in str(ei.value)
    if r.driver is not None:
        out = r.c(path)
        assert out["bytes"][0] == c_bytes, (path, out)
        assert out["load"][0] == c_load, (path, out)
        assert out["load"][1] == 0  # the table is zeroed on failure


N_BAD = 24


@pytest.mark.parametrize("case", range(N_BAD))
def test_defective_tables_are_refused(robot, tmp_path, case):
    r = robot("planar3")
    cases = list(bad_tables(r.data))
    assert len(cases) == N_BAD
    label, data, message, c_bytes, c_load = cases[case]
    path = tmp_path / "table.bin"
    path.write_bytes(data)
    assert_refused(r, path, message, c_bytes, c_load)


def test_missing_file(robot, tmp_path):
    assert_refused(robot("scara4"), tmp_path / "nothing.bin", "cannot read", ERR_IO, ERR_IO)


def test_table_of_another_robot_is_refused(robot, tmp_path):
    path = tmp_path / "table.bin"
    path.write_bytes(robot("planar3").data)
    assert_refused(robot("scara4"), path, r"table.bin: belongs to robot 'planar3', not 'scara4'",
                   ERR_MISMATCH, ERR_MISMATCH)


def test_table_with_another_dt_is_refused(robot, tmp_path):
    data = rebuilt(tmp_path, "planar3", "dt: 0.001", "dt: 0.002")
    path = tmp_path / "table.bin"
    path.write_bytes(data)
    assert_refused(robot("planar3"), path, r"dt = 0.002 s, this build of 'planar3' has dt = 0.001 s",
                   ERR_MISMATCH, ERR_MISMATCH)


def test_table_with_another_trajectory_is_refused(robot, tmp_path):
    data = rebuilt(tmp_path, "planar3", 'lambda_d: {q3: "5 + sin(t)"}', 'lambda_d: {q3: "6 + sin(t)"}')
    r = robot("planar3")
    assert len(data) == len(r.data) and data != r.data
    path = tmp_path / "table.bin"
    path.write_bytes(data)
    assert_refused(r, path, "made from another robot.yaml or trajectory", ERR_MISMATCH, ERR_MISMATCH)


# ---- size --------------------------------------------------------------------------------------

def test_ur6_table_size_and_time(robot):
    import time

    t0 = time.perf_counter()
    r = robot("ur6")
    n, m, p1, p2 = tables._dims(r.build)
    assert (n, m, p1, p2) == (6, 5, 14, 36)
    assert r.build.spec.trajectory.n_ticks == 10001
    # a row: q2d, dq2d, ddq2d (15), lam_d (1), W1 (1 x 14, whole), W2 (5 x 36) stored from the
    # columns 0, 0, 8, 12, 28 (the first non-zero columns 0, 1, 8, 15, 29 rounded down to 4)
    assert len(r.data) == 128 + 8 * 10001 * (15 + 1 + 14 + (36 + 36 + 28 + 24 + 8)) + 8 < 50e6
    tab = r.tf.load_table(r.table_path)
    k = 7777
    q2d, dq2d, ddq2d, _ = r.pkg.model.desired(k * tab.dt)
    w2 = r.pkg.model.w2(q2d, dq2d, dq2d, ddq2d)
    assert np.abs(tab.W2[k] - w2).max() <= 1e-12 * max(1.0, np.abs(w2).max())
    assert time.perf_counter() - t0 < 60
