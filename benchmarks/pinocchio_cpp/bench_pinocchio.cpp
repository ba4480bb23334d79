// Per-call time of Pinocchio's C++ rnea and computeJointTorqueRegressor on a serial chain
// read from a text file (written by benchmarks/bench_pinocchio_cpp.py from a robot.yaml):
//   line 1: n
//   per joint: kind(R|P) ax ay az  R00..R22 (row-major)  px py pz  mass cx cy cz  Ixx Ixy Ixz Iyy Iyz Izz (about the COM)
// Usage: bench_pinocchio MODEL.txt [N]
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/regressor.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <vector>

using pinocchio::SE3;

static double best_ns(const std::vector<double> &runs) { return *std::min_element(runs.begin(), runs.end()); }

int main(int argc, char **argv)
{
    if (argc < 2) { std::fprintf(stderr, "usage: %s MODEL.txt [N]\n", argv[0]); return 2; }
    const long N = argc > 2 ? std::atol(argv[2]) : 100000;
    std::ifstream in(argv[1]);
    int n = 0;
    in >> n;
    pinocchio::Model model;
    pinocchio::JointIndex parent = 0;
    for (int i = 0; i < n; ++i) {
        char kind; Eigen::Vector3d axis, p, c; Eigen::Matrix3d R, I; double mass;
        in >> kind >> axis[0] >> axis[1] >> axis[2];
        for (int r = 0; r < 3; ++r) for (int k = 0; k < 3; ++k) in >> R(r, k);
        in >> p[0] >> p[1] >> p[2] >> mass >> c[0] >> c[1] >> c[2];
        in >> I(0, 0) >> I(0, 1) >> I(0, 2) >> I(1, 1) >> I(1, 2) >> I(2, 2);
        I(1, 0) = I(0, 1); I(2, 0) = I(0, 2); I(2, 1) = I(1, 2);
        const std::string name = "j" + std::to_string(i);
        // the cheapest joint model for the axis, as Pinocchio's URDF parser would choose
        if (kind == 'R' && axis == Eigen::Vector3d::UnitZ()) parent = model.addJoint(parent, pinocchio::JointModelRZ(), SE3(R, p), name);
        else if (kind == 'R' && axis == Eigen::Vector3d::UnitX()) parent = model.addJoint(parent, pinocchio::JointModelRX(), SE3(R, p), name);
        else if (kind == 'R' && axis == Eigen::Vector3d::UnitY()) parent = model.addJoint(parent, pinocchio::JointModelRY(), SE3(R, p), name);
        else if (kind == 'R') parent = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), SE3(R, p), name);
        else if (axis == Eigen::Vector3d::UnitZ()) parent = model.addJoint(parent, pinocchio::JointModelPZ(), SE3(R, p), name);
        else parent = model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), SE3(R, p), name);
        model.appendBodyToJoint(parent, pinocchio::Inertia(mass, c, I), SE3::Identity());
    }
    if (!in) { std::fprintf(stderr, "%s: malformed model file\n", argv[1]); return 2; }
    pinocchio::Data data(model);
    Eigen::VectorXd q = Eigen::VectorXd::Random(n), v = Eigen::VectorXd::Random(n), a = Eigen::VectorXd::Random(n);
    std::vector<double> rnea_runs, reg_runs;
    double sink = 0.0;
    for (int rep = 0; rep < 5; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        for (long k = 0; k < N; ++k) { q[0] += 1e-12; sink += pinocchio::rnea(model, data, q, v, a)[0]; }
        auto t1 = std::chrono::steady_clock::now();
        for (long k = 0; k < N / 10; ++k) { q[0] += 1e-12; sink += pinocchio::computeJointTorqueRegressor(model, data, q, v, a)(0, 0); }
        auto t2 = std::chrono::steady_clock::now();
        rnea_runs.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / N);
        reg_runs.push_back(std::chrono::duration<double, std::nano>(t2 - t1).count() / (N / 10));
    }
    std::printf("rnea_ns %.1f\nregressor_ns %.1f\nsink %g\n", best_ns(rnea_runs), best_ns(reg_runs), sink);
    return 0;
}
