"""Writes panda_draw.csv, the path of examples/panda/panda_draw.yaml: on the table z = 0.45 m,
one turn of a 6 cm circle, then the word "ahc" in one stroke (as CAM software would
export it: t, x, y, z at 100 Hz).  Every stroke starts and ends at rest (the rest-to-rest
law of the waypoints, ahcgen/motion/target.py), so the sampled path is smooth.

    python examples/panda/make_panda_draw.py
"""
from pathlib import Path

import numpy as np

from ahcgen.motion.target import PEAK_VELOCITY, rest_to_rest

Z = 0.45
RATE = 100.0  # samples per second
SPEED = 0.08  # m/s, the largest along a straight stroke


def law(x):
    return rest_to_rest(x)[0]


def circle(centre, radius, duration):
    s = law(np.arange(0.0, duration, 1.0 / RATE) / duration)
    a = 2 * np.pi * s
    return np.c_[centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)]


def stroke(a, b):
    duration = max(PEAK_VELOCITY * np.linalg.norm(np.subtract(b, a)) / SPEED, 0.3)
    s = law(np.arange(0.0, duration, 1.0 / RATE) / duration)[:, None]
    return np.asarray(a) + s * (np.asarray(b) - np.asarray(a))


def word(origin, h):
    """'ahc' as one polyline, letters h high (x forward, y to the left: written along -y)."""
    x0, y0 = origin
    pts = [  # a: a closed bowl and its stem
        (0, 0), (0.5, 0), (0.5, -0.5), (0, -0.5), (0, 0), (0.5, 0), (0, 0),
        # h: up the stem, the arch, down
        (0, -0.8), (1, -0.8), (0, -0.8), (0.5, -0.8), (0.5, -1.3), (0, -1.3),
        # c
        (0, -2.1), (0, -1.6), (0.5, -1.6), (0.5, -2.1)]
    return [(x0 + h * p[0], y0 + h * p[1]) for p in pts]


def main():
    parts = [circle((0.40, 0.10), 0.06, 5.0)]
    start = parts[0][-1]
    letters = word((0.40, 0.02), 0.06)
    path = [start] + letters
    for a, b in zip(path[:-1], path[1:]):
        parts.append(stroke(a, b))
    parts.append(np.array([path[-1]]))
    xy = np.vstack(parts)
    t = np.arange(len(xy)) / RATE
    out = Path(__file__).with_name("panda_draw.csv")
    with out.open("w") as f:
        f.write("t,x,y,z\n")
        for ti, (x, y) in zip(t, xy):
            f.write(f"{ti:.2f},{x:.6f},{y:.6f},{Z}\n")
    print(f"wrote {out}: {len(t)} samples, {t[-1]:.2f} s")


if __name__ == "__main__":
    main()
