// Pinocchio's C++ rnea and computeJointTorqueRegressor (+ Y theta) as timed cases of the
// one-binary benchmark (benchmarks/bench_vs_rnea.py): a C API so that the C driver
// (driver.c.jinja) calls them exactly like the generated controllers' cases.
// A model file (written by bench_pinocchio_cpp.model_text from a robot.yaml):
//   line 1: n
//   per joint: kind(R|P) ax ay az  R00..R22 (row-major)  px py pz  mass cx cy cz  Ixx Ixy Ixz Iyy Iyz Izz (about the COM)
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/regressor.hpp>

#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

using pinocchio::SE3;

namespace {
struct Robot {
    pinocchio::Model model;
    std::unique_ptr<pinocchio::Data> data;
    Eigen::VectorXd q, v, a, theta, tau;
};
std::vector<std::unique_ptr<Robot>> robots;
}  // namespace

extern "C" int pin_load(const char *path)
{
    std::ifstream in(path);
    int n = 0;
    in >> n;
    auto r = std::make_unique<Robot>();
    pinocchio::Model &model = r->model;
    pinocchio::JointIndex parent = 0;
    for (int i = 0; i < n; ++i) {
        char kind; Eigen::Vector3d axis, p, c; Eigen::Matrix3d R, I; double mass;
        in >> kind >> axis[0] >> axis[1] >> axis[2];
        for (int row = 0; row < 3; ++row) for (int k = 0; k < 3; ++k) in >> R(row, k);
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
    if (!in) { std::fprintf(stderr, "%s: malformed model file\n", path); return -1; }
    r->data = std::make_unique<pinocchio::Data>(model);
    r->q = Eigen::VectorXd::Constant(n, 0.3);
    r->v = Eigen::VectorXd::Constant(n, 0.2);
    r->a = Eigen::VectorXd::Constant(n, 0.1);
    r->theta.resize(10 * n);
    for (int i = 0; i < n; ++i) r->theta.segment<10>(10 * i) = model.inertias[i + 1].toDynamicParameters();
    r->tau.resize(n);
    robots.push_back(std::move(r));
    return static_cast<int>(robots.size()) - 1;
}

// CALLS calls of pinocchio::rnea; the first joint moves by 1e-12 per call and tau[0] goes to
// the returned checksum, so nothing is hoisted.
extern "C" double pin_rnea(int h, long calls)
{
    Robot &r = *robots[h];
    double sink = 0.0;
    for (long k = 0; k < calls; ++k) {
        r.q[0] += 1e-12;
        sink += pinocchio::rnea(r.model, *r.data, r.q, r.v, r.a)[0];
    }
    return sink;
}

// CALLS calls of computeJointTorqueRegressor followed by tau = Y theta (the regressor form
// of the same inverse dynamics).
extern "C" double pin_regressor(int h, long calls)
{
    Robot &r = *robots[h];
    double sink = 0.0;
    for (long k = 0; k < calls; ++k) {
        r.q[0] += 1e-12;
        const auto &Y = pinocchio::computeJointTorqueRegressor(r.model, *r.data, r.q, r.v, r.a);
        r.tau.noalias() = Y * r.theta;
        sink += r.tau[0];
    }
    return sink;
}
