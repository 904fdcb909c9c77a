// pin_main.cpp -- the generated controller and Pinocchio, side by side in one process.
//
// Builds the Pinocchio model of the robot in the input file (hb.h): joint i is added to
// joint i-1 with the robot file's fixed `origin` as its placement and a revolute (prismatic)
// joint about (along) the axis: RX/RY/RZ (PX/PY/PZ) for a coordinate axis,
// RevoluteUnaligned (PrismaticUnaligned) otherwise; the link's mass, COM and inertia about
// the COM (link frame) are appended to the joint as its body, and the drive armature is the
// joint's model.armature (on the diagonal of M in rnea and crba). Gravity is the robot's.
//
// Then writes, for the first `ncheck` stored states, M (symmetrised), G, C and the torque of
// every route to the check file, and times (ns per call, see hb.h):
//   control_law      <p>_control_law of the generated C
//   step             <p>_step of the generated C
//   pin_rnea         one plain pinocchio::rnea(q, qd, qddr): the unit of the report
//   pin_crba_route   tau = M a_r + C v + G - Ku x with crba + computeCoriolisMatrix +
//                    computeGeneralizedGravity, a_r = qddr - Ka x, v = qd - Kv x
//   pin_rnea2_route  tau = rnea(q, (qd+v)/2, a_r) - rnea_nogravity(q, (qd-v)/2, 0) - Ku x
//                    (C(q,qd) v = h((qd+v)/2) - h((qd-v)/2), h(w) = C(q,w) w)
//   pin_crba, pin_coriolis, pin_gravity: the three calls of the crba route, alone
//
// usage: hb_pin INPUT CHECK_OUTPUT
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#if __has_include(<pinocchio/multibody.hpp>)
#include <pinocchio/multibody.hpp>  // Pinocchio 4
#else
#include <pinocchio/multibody/data.hpp>  // Pinocchio 3
#include <pinocchio/multibody/model.hpp>
#endif
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include "hb.h"

namespace {

using Eigen::Map;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using RowMajor3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
using GainMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Bench {
    pinocchio::Model model, model_ng;  // model_ng: the same robot without gravity
    pinocchio::Data *data = nullptr, *data_ng = nullptr;
    int n = 0;
    bool scalar = false;
    double a = 0, b = 0, r = 0;
    GainMatrix ka, kv, ku;
    // work vectors, allocated once
    VectorXd e, ed, x, ar, v, s, plus, minus, zero, tau;
    double sink = 0;
};

Bench bench;

bool is_unit(const Vector3d &axis, int k)
{
    return axis == Vector3d::Unit(k);
}

pinocchio::Model build_model(const hb_input &in)
{
    pinocchio::Model model;
    pinocchio::JointIndex parent = 0;
    for (int i = 0; i < in.ndof; ++i) {
        const hb_joint &j = in.joint[i];
        const pinocchio::SE3 placement(Map<const RowMajor3>(j.rotation).eval(),
                                       Map<const Vector3d>(j.position));
        const Vector3d axis = Map<const Vector3d>(j.axis);
        const std::string name = "joint" + std::to_string(i);
        pinocchio::JointIndex id;
        if (j.kind == 0) {
            if (is_unit(axis, 0)) {
                id = model.addJoint(parent, pinocchio::JointModelRX(), placement, name);
            } else if (is_unit(axis, 1)) {
                id = model.addJoint(parent, pinocchio::JointModelRY(), placement, name);
            } else if (is_unit(axis, 2)) {
                id = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name);
            } else {
                id = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), placement, name);
            }
        } else {
            if (is_unit(axis, 0)) {
                id = model.addJoint(parent, pinocchio::JointModelPX(), placement, name);
            } else if (is_unit(axis, 1)) {
                id = model.addJoint(parent, pinocchio::JointModelPY(), placement, name);
            } else if (is_unit(axis, 2)) {
                id = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name);
            } else {
                id = model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), placement, name);
            }
        }
        const pinocchio::Inertia body(j.mass, Map<const Vector3d>(j.com), Map<const RowMajor3>(j.inertia).eval());
        model.appendBodyToJoint(id, body, pinocchio::SE3::Identity());
        model.armature[model.joints[id].idx_v()] = j.armature;  // rnea and crba add it (Pinocchio >= 3)
        parent = id;
    }
    model.gravity = pinocchio::Motion(Map<const Vector3d>(in.gravity), Vector3d::Zero());
    return model;
}

struct State {
    Map<const VectorXd> q, qd, qr, qdr, qddr, ei;
    State(const double *p, int n)
        : q(p, n), qd(p + n, n), qr(p + 2 * n, n), qdr(p + 3 * n, n), qddr(p + 4 * n, n), ei(p + 5 * n, n)
    {
    }
};

// a_r, v and the feedback s = Ku x (Table 2: a_r = qddr - a ed - b e, v = qdr - a e - b ei,
// Ku x = r (ed + a e + b ei)).
inline void references(const State &st)
{
    Bench &B = bench;
    B.e.noalias() = st.q - st.qr;
    B.ed.noalias() = st.qd - st.qdr;
    if (B.scalar) {
        B.ar.noalias() = st.qddr - B.a * B.ed - B.b * B.e;
        B.v.noalias() = st.qdr - B.a * B.e - B.b * st.ei;
        B.s.noalias() = B.r * (B.ed + B.a * B.e + B.b * st.ei);
    } else {
        const int n = B.n;
        B.x.segment(0, n) = B.ed;
        B.x.segment(n, n) = B.e;
        B.x.segment(2 * n, n) = st.ei;
        B.ar.noalias() = st.qddr - B.ka * B.x;
        B.v.noalias() = st.qd - B.kv * B.x;
        B.s.noalias() = B.ku * B.x;
    }
}

// (a) M, C and G as matrices, then the law.
inline const VectorXd &route_crba(const State &st)
{
    Bench &B = bench;
    pinocchio::Data &d = *B.data;
    references(st);
    pinocchio::crba(B.model, d, st.q);
    pinocchio::computeCoriolisMatrix(B.model, d, st.q, st.qd);
    pinocchio::computeGeneralizedGravity(B.model, d, st.q);
    B.tau.noalias() = d.M.selfadjointView<Eigen::Upper>() * B.ar;
    B.tau.noalias() += d.C * B.v;
    B.tau += d.g - B.s;
    return B.tau;
}

// (b) two Newton-Euler passes, the second without gravity.
inline const VectorXd &route_rnea2(const State &st)
{
    Bench &B = bench;
    references(st);
    B.plus.noalias() = 0.5 * (st.qd + B.v);
    B.minus.noalias() = 0.5 * (st.qd - B.v);
    const VectorXd &first = pinocchio::rnea(B.model, *B.data, st.q, B.plus, B.ar);
    const VectorXd &second = pinocchio::rnea(B.model_ng, *B.data_ng, st.q, B.minus, B.zero);
    B.tau.noalias() = first - second - B.s;
    return B.tau;
}

int time_crba_route(const hb_input *in, double *samples)
{
    double sink = 0;
    HB_TIME(in, samples, {
        State st(q, hb_n);
        sink += route_crba(st)[0];
    });
    bench.sink += sink;
    return 0;
}

int time_rnea2_route(const hb_input *in, double *samples)
{
    double sink = 0;
    HB_TIME(in, samples, {
        State st(q, hb_n);
        sink += route_rnea2(st)[0];
    });
    bench.sink += sink;
    return 0;
}

int time_rnea(const hb_input *in, double *samples)
{
    double sink = 0;
    HB_TIME(in, samples, {
        State st(q, hb_n);
        sink += pinocchio::rnea(bench.model, *bench.data, st.q, st.qd, st.qddr)[0];
    });
    bench.sink += sink;
    return 0;
}

int time_crba(const hb_input *in, double *samples)
{
    double sink = 0;
    HB_TIME(in, samples, {
        State st(q, hb_n);
        sink += pinocchio::crba(bench.model, *bench.data, st.q)(0, 0);
    });
    bench.sink += sink;
    return 0;
}

int time_coriolis(const hb_input *in, double *samples)
{
    double sink = 0;
    HB_TIME(in, samples, {
        State st(q, hb_n);
        sink += pinocchio::computeCoriolisMatrix(bench.model, *bench.data, st.q, st.qd)(0, 0);
    });
    bench.sink += sink;
    return 0;
}

int time_gravity(const hb_input *in, double *samples)
{
    double sink = 0;
    HB_TIME(in, samples, {
        State st(q, hb_n);
        sink += pinocchio::computeGeneralizedGravity(bench.model, *bench.data, st.q)[0];
    });
    bench.sink += sink;
    return 0;
}

void write_check(const hb_input &in, const char *path)
{
    FILE *f = std::fopen(path, "w");
    if (!f) {
        std::fprintf(stderr, "cannot write %s\n", path);
        std::exit(2);
    }
    const int n = in.ndof;
    VectorXd ours(n);
    double worst_a = 0, worst_b = 0;
    for (int k = 0; k < in.ncheck; ++k) {
        const double *p = HB_STATE(&in, k);
        State st(p, n);
        hb_control_law(p, p + n, p + 2 * n, p + 3 * n, p + 4 * n, p + 5 * n, ours.data());
        hb_print_vector(f, "tau_hinfgen", k, ours.data(), n);
        VectorXd a = route_crba(st);
        hb_print_vector(f, "tau_pin_crba", k, a.data(), n);
        VectorXd b = route_rnea2(st);
        hb_print_vector(f, "tau_pin_rnea2", k, b.data(), n);
        pinocchio::Data &d = *bench.data;
        MatrixXd M = pinocchio::crba(bench.model, d, st.q);
        M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
        GainMatrix Mr = M;  // row-major, like the C
        hb_print_vector(f, "M", k, Mr.data(), n * n);
        GainMatrix C = pinocchio::computeCoriolisMatrix(bench.model, d, st.q, st.qd);
        hb_print_vector(f, "C", k, C.data(), n * n);
        VectorXd G = pinocchio::computeGeneralizedGravity(bench.model, d, st.q);
        hb_print_vector(f, "G", k, G.data(), n);
        VectorXd rn = pinocchio::rnea(bench.model, d, st.q, st.qd, st.qddr);
        hb_print_vector(f, "rnea", k, rn.data(), n);
        const double scale = std::max(1.0, ours.lpNorm<Eigen::Infinity>());
        worst_a = std::max(worst_a, (a - ours).lpNorm<Eigen::Infinity>() / scale);
        worst_b = std::max(worst_b, (b - ours).lpNorm<Eigen::Infinity>() / scale);
    }
    std::fclose(f);
    std::printf("check pin_crba_route %.3g\ncheck pin_rnea2_route %.3g\n", worst_a, worst_b);
}

}  // namespace

int main(int argc, char **argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s INPUT CHECK_OUTPUT\n", argv[0]);
        return 2;
    }
    hb_input in;
    if (hb_read(argv[1], &in) != 0) {
        return 2;
    }
    const int n = in.ndof;
    if (n != hb_ndof()) {
        std::fprintf(stderr, "input has %d joints, controller %s has %d\n", n, hb_prefix(), hb_ndof());
        return 2;
    }
    Bench &B = bench;
    B.n = n;
    B.model = build_model(in);
    B.model_ng = B.model;
    B.model_ng.gravity.setZero();
    B.data = new pinocchio::Data(B.model);
    B.data_ng = new pinocchio::Data(B.model_ng);
    B.scalar = in.scalar != 0;
    B.a = in.a;
    B.b = in.b;
    B.r = in.r;
    B.ka = Map<const GainMatrix>(in.ka, n, 3 * n);
    B.kv = Map<const GainMatrix>(in.kv, n, 3 * n);
    B.ku = Map<const GainMatrix>(in.ku, n, 3 * n);
    for (VectorXd *w : {&B.e, &B.ed, &B.ar, &B.v, &B.s, &B.plus, &B.minus, &B.zero, &B.tau}) {
        w->setZero(n);
    }
    B.x.setZero(3 * n);
    if (B.model.nq != n || B.model.nv != n) {
        std::fprintf(stderr, "pinocchio model has nq = %d, nv = %d, expected %d\n", int(B.model.nq),
                     int(B.model.nv), n);
        return 2;
    }
    std::printf("prefix %s\nndof %d\nstates %d\npinocchio %s\neigen %d.%d.%d\nscalar_gains %d\n", hb_prefix(), n,
                in.nstates, PINOCCHIO_VERSION, EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION,
                in.scalar);
    write_check(in, argv[2]);
    hb_case cases[] = {
        {"pin_rnea", time_rnea, nullptr},
        {"control_law", hb_time_control_law, nullptr},
        {"step", hb_time_step, nullptr},
        {"pin_crba_route", time_crba_route, nullptr},
        {"pin_rnea2_route", time_rnea2_route, nullptr},
        {"pin_crba", time_crba, nullptr},
        {"pin_coriolis", time_coriolis, nullptr},
        {"pin_gravity", time_gravity, nullptr},
    };
    const int status = hb_run_cases(&in, cases, int(sizeof cases / sizeof cases[0]));
    std::printf("sink %g\n", B.sink);
    delete B.data;
    delete B.data_ng;
    std::free(in.states);
    return status == 0 ? 0 : 3;
}
