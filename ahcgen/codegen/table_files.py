"""The table backend's files: the readers of table.bin, ``tablefile.py`` for Python and
``c/<name>_table.[ch]`` for C, rendered from the format constants of ahcgen/tables.py (its
docstring is the format's definition).  table.bin itself is streamed by the build
(tables.stream_table), never rendered."""
from __future__ import annotations

import struct

from ..tables import (END_MAGIC, HEADER_FIELDS, HEADER_FORMAT, HEADER_OFFSETS, HEADER_SIZE, MAGIC, NAME_SIZE,
                      ROW_BLOCKS, TRAILER_FORMAT, TRAILER_SIZE, VERSION, _dims, _robot_field, crc32_table,
                      table_layout)
from .render import Artefact


def render_context(build) -> dict:
    """What the reader templates need: dimensions, identity and the format constants."""
    spec = build.spec
    n, m, p1, p2 = _dims(build)
    _robot_field(spec)
    rows = table_layout(build)
    dt = float(spec.trajectory.dt)
    return {
        "name": spec.name, "NAME": spec.name.upper(),
        "n": n, "m": m, "p1": p1, "p2": p2,
        "input_hash": spec.input_hash,
        "dt": repr(dt), "dt_hex": dt.hex(),
        "dt_bits": struct.unpack("<Q", struct.pack("<d", dt))[0],
        "n_ticks": spec.trajectory.n_ticks,
        "row_doubles": rows.row_doubles,
        "layout": rows.blocks(),
        "starts": {"W1": rows.W1.starts, "W2": rows.W2.starts},
        "row_blocks": ROW_BLOCKS,
        "magic": MAGIC, "magic_repr": repr(MAGIC), "magic_c": ", ".join(f"0x{b:02x}" for b in MAGIC),
        "end_magic_repr": repr(END_MAGIC), "end_magic_c": ", ".join(f"0x{b:02x}" for b in END_MAGIC),
        "version": VERSION, "header_size": HEADER_SIZE, "header_format_repr": repr(HEADER_FORMAT),
        "header_fields_repr": repr(tuple(f for f, _ in HEADER_FIELDS)), "offsets": HEADER_OFFSETS,
        "name_size": NAME_SIZE, "trailer_format_repr": repr(TRAILER_FORMAT), "trailer_size": TRAILER_SIZE,
        "crc_table_lines": [" ".join(f"0x{c:08x}u," for c in chunk)
                            for chunk in (crc32_table()[i:i + 6] for i in range(0, 256, 6))],
    }


def reader_artefacts(build) -> list[Artefact]:
    """_table_layout.py (what the static tablefile.py reads), tablefile.py, c/<name>_table.h and .c."""
    ctx = render_context(build)
    name = build.spec.name
    return [Artefact("_table_layout.py", "_table_layout.py.jinja", ctx),
            Artefact("tablefile.py", static="tablefile.py"),
            Artefact(f"c/{name}_table.h", "c/table.h.jinja", ctx),
            Artefact(f"c/{name}_table.c", "c/table.c.jinja", ctx)]
