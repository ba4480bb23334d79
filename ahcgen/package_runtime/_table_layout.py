"""Placeholder of the generated ``_table_layout.py`` (templates/_table_layout.py.jinja), so
that tablefile.py imports in place; never copied into a package."""
ROBOT = "robot"
INPUT_SHA256 = "0" * 64
N_JOINTS = 1
N_INDEPENDENT = 1
N_THETA1 = 0
N_THETA2 = 0
N_TICKS = 0
DT = 0.001
ROW_DOUBLES = 3
#: block -> (offset, size) inside a row, in doubles
ROW_LAYOUT = {"q2d": [0, 1], "dq2d": [1, 1], "ddq2d": [2, 1], "lam_d": [3, 0], "W1": [3, 0], "W2": [3, 0]}
#: block -> the column where each of its rows is stored from
ROW_STARTS = {"W1": [], "W2": []}

FORMAT_VERSION = 2
MAGIC = b"AHCGTBL\x00"
END_MAGIC = b"TEND"
HEADER_SIZE = 128
HEADER_FIELDS = ("magic", "version", "header_size", "robot", "input_sha256", "n", "m", "p1", "p2", "dt", "n_ticks",
                 "row_doubles")
HEADER_FORMAT = "<8sII32s32sIIIIdQQ"
TRAILER_FORMAT = "<I4s"
TRAILER_SIZE = 8
