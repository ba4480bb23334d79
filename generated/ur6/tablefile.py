# copied verbatim by ahcgen from ahcgen/package_runtime/tablefile.py into every generated package; do not edit
"""Reader of table.bin, the off-line desired-trajectory table of this package's robot ROBOT
(desired-compensation controller (3.11)-(3.13)), ahcgen table format FORMAT_VERSION; the
constants and the build's identity are the generated ``_table_layout.py``.

    table = load_table()            # table.bin beside this module
    q2d, dq2d, ddq2d, lam_d, W1, W2 = table.row(k)

The file is read into memory once (a copy, as the C backend's: a table truncated or
rewritten on disk while a controller runs cannot touch it); q2d, dq2d, ddq2d, lam_d are
read-only views into that copy.  The file stores each row of W1, W2 from its first column
that can be non-zero (ROW_STARTS); W1, W2 are the whole matrices, zeros included, unpacked
on first access, and row(k) unpacks one tick.  A path that is not a regular file (a FIFO, a device) is refused
without blocking.  A file that is not
the table of this build (another robot, dimensions, dt, trajectory), truncated or
corrupted is refused with a TableError.  Needs only numpy.
"""
import functools
import operator
import os
import stat
import struct
import zlib

import numpy as _np

try:
    from ._table_layout import (DT, END_MAGIC, FORMAT_VERSION, HEADER_FIELDS, HEADER_FORMAT,  # noqa: F401
                                HEADER_SIZE, INPUT_SHA256, MAGIC, N_INDEPENDENT, N_JOINTS, N_THETA1, N_THETA2,
                                N_TICKS, ROBOT, ROW_DOUBLES, ROW_LAYOUT, ROW_STARTS, TRAILER_FORMAT, TRAILER_SIZE)
except ImportError:  # this file loaded on its own, outside its package: the constants of the file beside it
    import importlib.util as _util

    _spec = _util.spec_from_file_location(
        "_ahcgen_table_layout", os.path.join(os.path.dirname(os.path.abspath(__file__)), "_table_layout.py"))
    _layout = _util.module_from_spec(_spec)
    _spec.loader.exec_module(_layout)
    globals().update((k, v) for k, v in vars(_layout).items() if k.isupper())

_HEADER = struct.Struct(HEADER_FORMAT)
_TRAILER = struct.Struct(TRAILER_FORMAT)
_DEFAULT_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "table.bin")


class TableError(ValueError):
    """The file is not a valid table of this build."""


class TickRangeError(TableError, IndexError):
    """A control tick outside [0, n_ticks)."""


def _identity_problem(h):
    robot = h["robot"]
    if robot != ROBOT.encode("ascii").ljust(len(robot), b"\0"):
        return "belongs to robot %r, not %r" % (robot.rstrip(b"\0").decode("ascii", "replace"), ROBOT)
    for key, want in (("n", N_JOINTS), ("m", N_INDEPENDENT), ("p1", N_THETA1), ("p2", N_THETA2),
                      ("row_doubles", ROW_DOUBLES)):
        if h[key] != want:
            return "dimension %s = %d, this build of %r has %d" % (key, h[key], ROBOT, want)
    if struct.pack("<d", h["dt"]) != struct.pack("<d", DT):
        return "dt = %r s, this build of %r has dt = %r s" % (h["dt"], ROBOT, DT)
    if h["n_ticks"] != N_TICKS:
        return "%d ticks, this build of %r has %d" % (h["n_ticks"], ROBOT, N_TICKS)
    if h["input_sha256"].hex() != INPUT_SHA256:
        return ("made from another robot.yaml or trajectory (input sha256 %s..., this build %s...); "
                "rebuild the table" % (h["input_sha256"].hex()[:12], INPUT_SHA256[:12]))
    return None


def _validate(label, buf):
    """Check buf (the whole file) and return its header as a dict, or raise TableError."""
    size = len(buf)
    head = bytes(buf[:len(MAGIC)])
    if head != MAGIC:
        if size < len(MAGIC) and MAGIC.startswith(head):
            raise TableError("%s: truncated: %d bytes, shorter than the %d-byte header" % (label, size, HEADER_SIZE))
        raise TableError("%s: not an ahcgen table file (magic %r, expected %r)" % (label, head, MAGIC))
    if size < HEADER_SIZE:
        raise TableError("%s: truncated: %d bytes, shorter than the %d-byte header" % (label, size, HEADER_SIZE))
    h = dict(zip(HEADER_FIELDS, _HEADER.unpack_from(buf, 0)))
    if h["version"] != FORMAT_VERSION:
        raise TableError("%s: table format version %d, this reader reads version %d"
                         % (label, h["version"], FORMAT_VERSION))
    if h["header_size"] != HEADER_SIZE:
        raise TableError("%s: header size %d, format version %d has %d"
                         % (label, h["header_size"], FORMAT_VERSION, HEADER_SIZE))
    data_end = HEADER_SIZE + 8 * h["n_ticks"] * h["row_doubles"]
    expected = data_end + TRAILER_SIZE
    if size < expected:
        raise TableError("%s: truncated: %d bytes, the header announces %d (%d ticks of %d doubles)"
                         % (label, size, expected, h["n_ticks"], h["row_doubles"]))
    if size > expected:
        raise TableError("%s: %d bytes, the header announces %d: trailing data" % (label, size, expected))
    crc, end = _TRAILER.unpack_from(buf, data_end)
    if end != END_MAGIC:
        raise TableError("%s: no end marker %r at byte %d (found %r)" % (label, END_MAGIC, data_end + 4, end))
    with memoryview(buf) as view:
        actual = zlib.crc32(view[:data_end]) & 0xFFFFFFFF
    if actual != crc:
        raise TableError("%s: checksum mismatch: CRC-32 of the contents is %08x, the trailer says %08x "
                         "(corrupted file)" % (label, actual, crc))
    problem = _identity_problem(h)
    if problem is not None:
        raise TableError("%s: %s" % (label, problem))
    return h


class Table:
    """The desired trajectory and the regressors at it, one row per control tick.

    t (N,); q2d, dq2d, ddq2d (N, m); lam_d (N, n-m); W1 (N, n-m, p1); W2 (N, m, p2);
    Wd (N, m, p1+p2) = [E(q2d_k)' W1_k, W2_k] (computed on first access); rows (N, R)."""

    def __init__(self, path, buf, header):
        self.path = path
        self.robot = ROBOT
        self.input_sha256 = INPUT_SHA256
        self.n_ticks = int(header["n_ticks"])
        self.dt = float(header["dt"])
        self._buf = buf
        N = self.n_ticks
        self.rows = _np.frombuffer(buf, dtype="<f8", count=N * ROW_DOUBLES, offset=HEADER_SIZE).reshape(N, ROW_DOUBLES)
        block = {b: self.rows[:, off:off + size] for b, (off, size) in ROW_LAYOUT.items()}
        self.q2d = block["q2d"]
        self.dq2d = block["dq2d"]
        self.ddq2d = block["ddq2d"]
        self.lam_d = block["lam_d"]
        self._stored = {"W1": block["W1"], "W2": block["W2"]}
        self.t = _np.arange(N, dtype=float) * self.dt

    def __len__(self):
        return self.n_ticks

    def __repr__(self):
        return "<table of %s: %d ticks, dt = %r s, %s>" % (ROBOT, self.n_ticks, self.dt, self.path)

    @property
    def duration(self):
        return (self.n_ticks - 1) * self.dt

    @functools.cached_property
    def W1(self):
        """(N, n-m, p1), read-only."""
        return self._unpack("W1", self._stored["W1"], N_JOINTS - N_INDEPENDENT, N_THETA1)

    @functools.cached_property
    def W2(self):
        """(N, m, p2), read-only."""
        return self._unpack("W2", self._stored["W2"], N_INDEPENDENT, N_THETA2)

    @staticmethod
    def _unpack(name, stored, rows, cols):
        """The dense blocks (..., rows, cols) of the stored entries (..., size) of block NAME."""
        out = _np.zeros(stored.shape[:-1] + (rows, cols))
        off = 0
        for r, s in enumerate(ROW_STARTS[name]):
            out[..., r, s:] = stored[..., off:off + cols - s]
            off += cols - s
        out.flags.writeable = False
        return out

    @functools.cached_property
    def Wd(self):
        """(N, m, p1+p2): [E(q2d_k)' W1_k, W2_k], the whole regressor at the desired state."""
        from . import model

        N, m = self.n_ticks, N_INDEPENDENT
        E = _np.empty((N, N_JOINTS - m, m))
        for k in range(N):
            E[k] = model.E(self.q2d[k])
        out = _np.empty((N, m, N_THETA1 + N_THETA2))
        _np.matmul(E.transpose(0, 2, 1), self.W1, out=out[:, :, :N_THETA1])
        out[:, :, N_THETA1:] = self.W2
        out.flags.writeable = False
        return out

    def row(self, k):
        """(q2d, dq2d, ddq2d, lam_d, W1, W2) at tick k, 0 <= k < n_ticks (never clamped)."""
        k = self._tick(k)
        W1 = self._unpack("W1", self._stored["W1"][k], N_JOINTS - N_INDEPENDENT, N_THETA1)
        W2 = self._unpack("W2", self._stored["W2"][k], N_INDEPENDENT, N_THETA2)
        return self.q2d[k], self.dq2d[k], self.ddq2d[k], self.lam_d[k], W1, W2

    def stored_row(self, k):
        """(q2d, dq2d, ddq2d, lam_d, W1, W2) at tick k as the file stores them (W1, W2 the
        stored entries only, what the generated controllers read): views, no copy."""
        k = self._tick(k)
        return self.q2d[k], self.dq2d[k], self.ddq2d[k], self.lam_d[k], self._stored["W1"][k], self._stored["W2"][k]

    def _tick(self, k):
        try:
            k = operator.index(k)
        except TypeError:
            raise TypeError("tick must be an integer, got %s" % type(k).__name__) from None
        if not 0 <= k < self.n_ticks:
            raise TickRangeError("%s: tick %d outside the table [0, %d)" % (self.path, k, self.n_ticks))
        return k


def load_table(path=None):
    """Read and validate a table file (default: table.bin beside this module)."""
    path = _DEFAULT_PATH if path is None else os.fspath(path)
    try:
        # O_NONBLOCK: opening a FIFO for reading must not wait for a writer
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise TableError("%s: cannot read: %s" % (path, exc.strerror or exc)) from None
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            raise TableError("%s: not a regular file (a table is a file written by ahcgen build)" % path)
        try:
            buf = f.read()
        except OSError as exc:
            raise TableError("%s: cannot read: %s" % (path, exc.strerror or exc)) from None
    header = _validate(path, buf)
    return Table(path, buf, header)


__all__ = ["load_table", "Table", "TableError", "TickRangeError"]
