"""How much the robot-specific unrolling saves: operation counts of the Newton-Euler
controller tick (C1-C3 with adaptation) generated for the robot's own constant placements
versus the same recursion with generic placements (every joint placement a dense 3x3
rotation and a 3-vector, gravity a 3-vector: what a generic recursive implementation does
per tick).  Both are CSE'd by the same kernel machinery.  Not a test.

    python benchmarks/bench_customization.py
"""
from __future__ import annotations

from unittest import mock

import casadi as ca

from harness import JOINT_SPACE as ROBOTS


def generic_controller(cm):
    """The Newton-Euler controller kernel with symbolic placements (no structural zeros or
    ones): each placement's rotation and translation, and gravity, are extra kernel inputs."""
    from ahcgen import kernel
    from ahcgen.controllers import newton_euler as nec
    from ahcgen.symbolic import chain
    from ahcgen.symbolic import newton_euler as ne
    from ahcgen.symbolic.spatial import Transform, axis_rotation, const_vector

    free = []

    def joint_transform(joint, qi):
        R, p = ca.SX.sym(f"R{len(free)}", 3, 3), ca.SX.sym(f"p{len(free)}", 3)
        free.extend([R, p])
        if joint.kind == "revolute":
            return Transform(ca.mtimes(R, axis_rotation([0, 0, 1], ca.cos(qi), ca.sin(qi))), p)
        return Transform(R, p + R[:, 2] * qi)

    def motion_subspace(joint):
        z = const_vector([0, 0, 1])
        return (z, ca.SX.zeros(3, 1)) if joint.kind == "revolute" else (ca.SX.zeros(3, 1), z)

    g = ca.SX.sym("g", 3)
    free.append(g)

    def make_kernel(name, doc, inputs, outputs, **kw):
        extra = [("placements", ca.vertcat(*[ca.vec(x) for x in free]))]
        return kernel.make_kernel(name, doc, inputs + extra, outputs, **kw)

    with mock.patch.object(chain, "joint_transform", joint_transform), \
            mock.patch.object(chain, "motion_subspace", motion_subspace), \
            mock.patch.object(ne, "gravity_acceleration", lambda _: (ca.SX.zeros(3, 1), -g)), \
            mock.patch.object(nec, "chain_links", chain.chain_links), \
            mock.patch.object(nec, "make_kernel", make_kernel):
        return nec.newton_euler_controller(cm).kernel


def main() -> None:
    from ahcgen.controllers.newton_euler import newton_euler_controller
    from ahcgen.description.load import load_robot
    from ahcgen.symbolic.reduced import derive

    print(f"{'robot':<9} {'n':>2} {'customized':>11} {'generic':>8} {'saved':>6}   (total operations per tick)")
    for robot in ROBOTS:
        spec = load_robot(robot)
        cm = derive(spec)
        custom = newton_euler_controller(cm).kernel.op_counts()["total"]
        generic = generic_controller(cm).op_counts()["total"]
        print(f"{spec.name:<9} {spec.n:>2} {custom:>11} {generic:>8} {100 * (1 - custom / generic):>5.0f}%")


if __name__ == "__main__":
    main()
