"""Off-line desired-trajectory tables of the desired-compensation controller (3.11)-(3.13).

The regressors are evaluated on the desired trajectory only, so they are computed at build
time, once per control tick k = 0..N-1 (t_k = k dt, N = spec.trajectory.n_ticks), and
stored in ``generated/<name>/table.bin``.  The generated readers (``tablefile.py`` for
Python, ``c/<name>_table.[ch]`` for C) refuse a table that is not the one of their build.

Binary format, version 2 (this docstring, the constants below and ahcgen/table_layout.py are
its only definition; the templates receive every constant through their render context).  All numbers are
little-endian; no alignment padding inside the header (every field is naturally aligned).

    offset  size  field
         0     8  magic          b"AHCGTBL\\0"
         8     4  version        u32, = 2
        12     4  header_size    u32, = 128
        16    32  robot          robot name, ASCII, NUL padded (names longer than 32 refused)
        48    32  input_sha256   raw sha256 digest = bytes.fromhex(spec.input_hash)
        80     4  n              u32, joints
        84     4  m              u32, independent joints
        88     4  p1             u32, columns of W1 (base parameters theta1)
        92     4  p2             u32, columns of W2 (base parameters theta2)
        96     8  dt             f64, tick period in seconds (t_k = k dt)
       104     8  n_ticks        u64, N
       112     8  row_doubles    u64, R = 3m + (n-m) + |W1| + |W2| (the stored entries)
       120     8  (zero)         padding up to header_size
       128  8NR   rows           N rows of R float64:
                                   [q2d (m), dq2d (m), ddq2d (m), lam_d (n-m),
                                    W1 ((n-m) x p1), W2 (m x p2)], each W row by row,
                                    row r from its column starts[r] to the last
                                    (ahcgen/table_layout.py: the columns before are
                                    zero at every configuration)
    128+8NR    4  crc32          u32, zlib.crc32 of header + rows (every byte before it)
    132+8NR    4  end magic      b"TEND"

W1_k = w1(q2d, dq2d, dq2d, ddq2d)(t_k) and W2_k = w2(...)(t_k): the base-parameter
regressors of (3.1)-(3.2) at the desired state with v = dq2d, u = ddq2d.  The same input
gives the same bytes (no timestamps; the evaluation is deterministic).  Version 1 stored
the blocks whole (the zeros too); version 2 readers refuse it (rebuild the package).
"""
from __future__ import annotations

import hashlib
import io
import os
import shutil
import struct
import tempfile
import weakref
import zlib
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .codegen.outdir import crash_point
from .errors import InputError
from .table_layout import ROW_BLOCKS, table_layout

MAGIC = b"AHCGTBL\0"
VERSION = 2
HEADER_SIZE = 128
NAME_SIZE = 32
END_MAGIC = b"TEND"
#: header fields in file order: (name, struct code); the padding follows up to HEADER_SIZE
HEADER_FIELDS = (
    ("magic", "8s"),
    ("version", "I"),
    ("header_size", "I"),
    ("robot", f"{NAME_SIZE}s"),
    ("input_sha256", "32s"),
    ("n", "I"),
    ("m", "I"),
    ("p1", "I"),
    ("p2", "I"),
    ("dt", "d"),
    ("n_ticks", "Q"),
    ("row_doubles", "Q"),
)
HEADER_FORMAT = "<" + "".join(code for _, code in HEADER_FIELDS)
HEADER = struct.Struct(HEADER_FORMAT)
#: byte offset of every header field
HEADER_OFFSETS = {name: struct.calcsize("<" + "".join(c for _, c in HEADER_FIELDS[:i]))
                  for i, (name, _) in enumerate(HEADER_FIELDS)}
TRAILER_FORMAT = "<I4s"  # crc32, end magic
TRAILER = struct.Struct(TRAILER_FORMAT)
TRAILER_SIZE = TRAILER.size
CRC32_POLY = 0xEDB88320  # reflected IEEE 802.3 polynomial, as zlib

assert HEADER.size <= HEADER_SIZE and TRAILER_SIZE == 8
assert all(HEADER_OFFSETS[f] % struct.calcsize(c) == 0 for f, c in HEADER_FIELDS if not c.endswith("s"))


def crc32_table() -> list[int]:
    """The 256-entry table of the byte-wise CRC-32 (zlib's), for the C loader."""
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ CRC32_POLY if c & 1 else c >> 1
        table.append(c)
    return table


def _dims(build) -> tuple[int, int, int, int]:
    reg = build.regressors
    return build.spec.n, build.spec.m, len(reg.base1.columns), len(reg.base2.columns)


def _robot_field(spec) -> bytes:
    raw = spec.name.encode("ascii")
    if len(raw) > NAME_SIZE:
        raise InputError(spec.source, "name", f"{spec.name!r} is longer than {NAME_SIZE} "
                                              "characters, the limit of the table format")
    return raw


#: rows evaluated and written per block: about this many bytes of rows at a time, so the
#: build's memory does not grow with the trajectory's length
CHUNK_BYTES = 4 << 20
#: casadi threads evaluating the regressors of one block
MAP_THREADS = max(1, min(4, os.cpu_count() or 1))


def chunk_ticks(R: int) -> int:
    """Ticks per block for rows of R doubles."""
    return max(1, CHUNK_BYTES // (8 * max(R, 1)))


class _RowEvaluator:
    """The table's rows for ticks k0..k1-1, block by block.  The desired trajectory and the
    regressors are evaluated by casadi (Function.map over the block, straight into numpy
    buffers, no DM round trip).  The regressor Function is deliberately not CSE'd: casadi's
    cse rewrites some sums, which changes the last bit of a few entries."""

    def __init__(self, build):
        spec, cm, reg = build.spec, build.model, build.regressors
        self.spec, self.cm = spec, cm
        self.n, self.m, self.p1, self.p2 = _dims(build)
        self.N, self.dt = spec.trajectory.n_ticks, float(spec.trajectory.dt)
        self.layout = table_layout(build)
        self.R = self.layout.row_doubles
        # one output per tick: the stored entries of W1, then of W2 (ahcgen/table_layout.py)
        out = ca.vertcat(self.layout.W1.stored(reg.w1), self.layout.W2.stored(reg.w2))
        self.w = ca.Function("w_rows", [cm.config, cm.dq2, cm.v, cm.u], [out])
        self._maps: dict[int, tuple] = {}
        self._config = None

    def _mapped(self, f: ca.Function, C: int, key: str):
        """f mapped over C ticks, as a casadi buffer; the regressor map runs on casadi's
        threads (each tick evaluated exactly as alone: only the ticks are shared out)."""
        k = (key, C)
        if k not in self._maps:
            threads = min(MAP_THREADS, C)
            mapped = f.map(C, "thread", threads) if key == "w" and threads > 1 else f.map(C)
            self._maps[k] = mapped.buffer()
        return self._maps[k]

    def path(self):
        """The build's desired motion (gains.along.DesiredPath): configurations, q2d, dq2d,
        ddq2d, lam_d of every tick, computed once per robot for every consumer (on a surface
        by Newton continuation, for a task by its off-line solution)."""
        if self._config is None:
            from .gains.along import desired_path

            self._config = desired_path(self.cm.ck)  # computed once per robot, shared
        return self._config

    def configurations(self) -> np.ndarray:
        """(N, len(config)): the desired configurations (see ``path``)."""
        return self.path().config

    def _desired(self, k0: int, k1: int) -> list[np.ndarray]:
        return [np.ascontiguousarray(x) for x in self.path().desired(slice(k0, k1))]

    def block(self, k0: int, k1: int) -> np.ndarray:
        """Rows k0..k1-1 as a C-contiguous (k1-k0, R) float64 array."""
        C = k1 - k0
        q2d, dq2d, ddq2d, lam_d = self._desired(k0, k1)
        config = np.ascontiguousarray(self.configurations()[k0:k1])
        rows = np.empty((C, self.R))
        m, nd = self.m, self.n - self.m
        rows[:, 0:m], rows[:, m:2 * m], rows[:, 2 * m:3 * m], rows[:, 3 * m:3 * m + nd] = q2d, dq2d, ddq2d, lam_d
        buf, ev = self._mapped(self.w, C, "w")
        w = np.empty((C, self.R - 3 * m - nd))
        buf.set_arg(0, memoryview(config))
        buf.set_arg(1, memoryview(dq2d))
        buf.set_arg(2, memoryview(dq2d))
        buf.set_arg(3, memoryview(ddq2d))
        buf.set_res(0, memoryview(w))
        ev()
        rows[:, 3 * m + nd:] = w
        return rows

    def blocks(self):
        """(k0, rows) for every block, in order; then the non-finite check over them all
        (InputError naming the first bad tick, see evaluate_table)."""
        step = chunk_ticks(self.R)
        layout = self.layout.blocks()
        first, count = None, 0
        for k0 in range(0, self.N, step):
            rows = self.block(k0, min(self.N, k0 + step))
            bad = ~np.isfinite(rows).all(axis=1)
            if bad.any():
                count += int(bad.sum())
                if first is None:
                    j = int(np.argmax(bad))
                    first = (k0 + j, [key for key in ROW_BLOCKS
                                      if not np.isfinite(rows[j, layout[key][0]:layout[key][0] + layout[key][1]]).all()])
            yield k0, rows
        if first is not None:
            k, which = first
            raise InputError(self.spec.source, "trajectory",
                             f"leaves the valid region of the constraint at t = {k * self.dt:.6g} s "
                             f"(tick {k} of {self.N}): {', '.join(which)} not finite there "
                             f"({count} ticks affected)")


def evaluate_table(build) -> dict[str, np.ndarray]:
    """The table of ``build`` as arrays: t (N,), q2d, dq2d, ddq2d (N, m), lam_d (N, n-m),
    W1 (N, n-m, p1), W2 (N, m, p2); vectorized casadi evaluation (Function.map), block by
    block (the whole table is in memory here; the build streams it, see write_table).

    Raises InputError (file = the robot.yaml, key ``trajectory``) if any value is NaN or
    infinite, i.e. the trajectory leaves the region where the constraint is defined."""
    ev = _RowEvaluator(build)
    n, m, N = ev.n, ev.m, ev.N
    rows = np.empty((N, ev.R))
    for k0, block in ev.blocks():
        rows[k0:k0 + len(block)] = block
    out = {"t": np.arange(N, dtype=float) * ev.dt}
    for key, (off, size) in ev.layout.blocks().items():
        part = rows[:, off:off + size]
        out[key] = ev.layout.block(key).unpack(part) if key in ("W1", "W2") else np.ascontiguousarray(part)
    return out


def _header(build) -> bytes:
    spec = build.spec
    n, m, p1, p2 = _dims(build)
    values = {"magic": MAGIC, "version": VERSION, "header_size": HEADER_SIZE,
              "robot": _robot_field(spec), "input_sha256": bytes.fromhex(spec.input_hash),
              "n": n, "m": m, "p1": p1, "p2": p2, "dt": float(spec.trajectory.dt),
              "n_ticks": spec.trajectory.n_ticks, "row_doubles": table_layout(build).row_doubles}
    return HEADER.pack(*(values[f] for f, _ in HEADER_FIELDS)).ljust(HEADER_SIZE, b"\0")


def table_bytes(build, arrays: dict[str, np.ndarray] | None = None) -> bytes:
    """The contents of table.bin (format v2, see the module docstring), in memory."""
    if arrays is None:
        out = io.BytesIO()
        write_table(build, out)
        return out.getvalue()
    layout = table_layout(build)
    N = build.spec.trajectory.n_ticks
    header = _header(build)
    rows = np.concatenate([layout.block(b).pack(arrays[b]) if b in ("W1", "W2") else arrays[b].reshape(N, -1)
                           for b in ROW_BLOCKS], axis=1)
    assert rows.shape == (N, layout.row_doubles)
    data = np.ascontiguousarray(rows, dtype="<f8").tobytes()
    crc = zlib.crc32(data, zlib.crc32(header))
    return header + data + TRAILER.pack(crc, END_MAGIC)


def write_table(build, out) -> tuple[str, int]:
    """Stream table.bin into the binary file object ``out``, block by block (memory does not
    grow with the trajectory), CRC and sha256 computed on the way.  Returns (sha256 hex,
    size in bytes).  Raises InputError as evaluate_table (``out`` then holds a partial file)."""
    ev = _RowEvaluator(build)
    header = _header(build)
    sha = hashlib.sha256(header)
    crc = zlib.crc32(header)
    out.write(header)
    size = len(header)
    for _, rows in ev.blocks():
        data = memoryview(np.ascontiguousarray(rows, dtype="<f8")).cast("B")
        crc = zlib.crc32(data, crc)
        sha.update(data)
        out.write(data)
        size += len(data)
        crash_point("table")  # a test hook: AHCGEN_CRASH_AT=table kills the build while it streams
    trailer = TRAILER.pack(crc, END_MAGIC)
    sha.update(trailer)
    out.write(trailer)
    return sha.hexdigest(), size + len(trailer)


@dataclass
class TableFile:
    """table.bin streamed to a file: where it is, its sha256 and size.  A temporary file is
    removed when this object goes away, unless it was moved into a build's output."""

    path: Path
    sha256: str
    size: int
    temporary: bool = True

    def __post_init__(self):
        self._finalizer = weakref.finalize(self, _unlink, str(self.path)) if self.temporary else None

    def read_bytes(self) -> bytes:
        return Path(self.path).read_bytes()

    def move_to(self, dest: Path) -> None:
        """Move the file to ``dest`` (a rename on one file system, else a streamed copy);
        it is then no longer temporary."""
        shutil.move(str(self.path), str(dest))
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        self.path, self.temporary = Path(dest), False


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _create_temporary(directory: Path) -> tuple[int, str]:
    """A new file ``.table.<random>.bin`` in ``directory``, opened for writing, with the mode
    of the umask (mkstemp's 0600 would end up in the output: another account could not read
    the package's table)."""
    for _ in range(100):
        name = str(directory / f".table.{os.urandom(6).hex()}.bin")
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), name
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary table name in {directory}")


def stream_table(build, directory: str | Path | None = None) -> TableFile:
    """table.bin of ``build`` written block by block to a temporary file in ``directory``
    (default: the system's temporary directory; ``ahcgen build``: its staging folder)."""
    if directory is not None:
        Path(directory).mkdir(parents=True, exist_ok=True)
    fd, name = _create_temporary(Path(directory) if directory is not None else Path(tempfile.gettempdir()))
    try:
        with os.fdopen(fd, "wb", buffering=1 << 20) as f:
            sha, size = write_table(build, f)
    except BaseException:
        _unlink(name)
        raise
    return TableFile(Path(name), sha, size)


def reader_files(build) -> dict[str, bytes]:
    """The table variant's rendered files (all but table.bin): the Python reader
    tablefile.py and the C loader c/<name>_table.h, c/<name>_table.c (the table backend's
    manifest, ahcgen/codegen/table_files.py)."""
    from .codegen.render import produce
    from .codegen.table_files import reader_artefacts

    return produce(reader_artefacts(build))


def table_files(build) -> dict[str, bytes]:
    """Files of the table variant, relative to generated/<name>/: table.bin (in memory; the
    build streams it instead, see stream_table), tablefile.py and the C loader."""
    return {"table.bin": table_bytes(build)} | reader_files(build)


__all__ = ["evaluate_table", "table_bytes", "table_files", "reader_files", "write_table", "stream_table",
           "TableFile", "chunk_ticks", "MAGIC", "VERSION",
           "HEADER_SIZE", "HEADER_FIELDS", "HEADER_OFFSETS", "END_MAGIC", "TRAILER_SIZE",
           "ROW_BLOCKS", "table_layout"]
