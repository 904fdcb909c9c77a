/*
 * Generic checks of a generated controller, compiled once per model:
 *   cc -std=c89 -DHP=rm10 -DHPU=RM10 -I generated/rm10 check_controller.c generated/rm10/rm10_hinf.c ... -lm
 * Prints one line per failed check and "N passed, M failed" at the end; exits non-zero on failure.
 */
#include <math.h>
#include <stdio.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define STR_(a) #a
#define STR(a) STR_(a)
#define FN(name) CAT(HP, CAT(_, name))
#define MAC(name) CAT(HPU, CAT(_, name))
#define HEADER(p, f) STR(CAT(p, f))

#include HEADER(HP, _hinf.h)
#include HEADER(HP, _traj.h)

#define N MAC(NDOF)
typedef FN(real) real;

static int passed = 0, failed = 0;

static void check(int ok, const char *what)
{
    if (ok) {
        ++passed;
    } else {
        ++failed;
        printf("FAIL: %s\n", what);
    }
}

static int finite(real x)
{
    return x - x == 0;
}

static int all_finite(const real x[])
{
    int i, ok = 1;
    for (i = 0; i < N; ++i) {
        ok = ok && finite(x[i]);
    }
    return ok;
}

static int all_zero(const real x[])
{
    int i, ok = 1;
    for (i = 0; i < N; ++i) {
        ok = ok && x[i] == 0;
    }
    return ok;
}

#ifdef HAS_LIMITS
static const real tau_max[N] = TAU_MAX; /* -DTAU_MAX="{60, 30}": the robot file's torque limits */
#endif

/* The generated clamp, restated: limits from the robot file, nothing without them. */
static void clamp_to_limits(real tau[])
{
#ifdef HAS_LIMITS
    int i;
    for (i = 0; i < N; ++i) {
        tau[i] = tau[i] > tau_max[i] ? tau_max[i] : (tau[i] < -tau_max[i] ? -tau_max[i] : tau[i]);
    }
#else
    (void)tau;
#endif
}

static real tol(void)
{
    return sizeof(real) == sizeof(float) ? (real)1e-4 : (real)1e-12;
}

static void fill(real x[], real base, real step)
{
    int i;
    for (i = 0; i < N; ++i) {
        x[i] = base + step * (real)i;
    }
}

static void test_mass_matrix_symmetric(void)
{
    real q[N], M[N * N];
    int i, j, sym = 1, posdiag = 1;
    fill(q, (real)0.3, (real)-0.41);
    FN(mass_matrix)(q, M);
    for (i = 0; i < N; ++i) {
        posdiag = posdiag && M[i * N + i] > 0;
        for (j = 0; j < N; ++j) {
            sym = sym && M[i * N + j] == M[j * N + i];
        }
    }
    check(sym, "M(q) is exactly symmetric");
    check(posdiag, "M(q) has a positive diagonal");
}

static void test_trajectory_boundaries(void)
{
    FN(traj) t;
    real q0[N], qf[N], qr[N], qdr[N], qddr[N];
    int i, ok0 = 1, okf = 1, okhold = 1, okmid = 1;
    fill(q0, (real)-0.2, (real)0.1);
    fill(qf, (real)0.5, (real)-0.3);
    check(FN(traj_init)(&t, q0, qf, (real)2.0) == 0, "traj_init accepts T = 2");
    FN(traj_eval)(&t, (real)0.0, qr, qdr, qddr);
    for (i = 0; i < N; ++i) {
        ok0 = ok0 && qr[i] == q0[i] && qdr[i] == 0 && qddr[i] == 0;
    }
    FN(traj_eval)(&t, (real)2.0, qr, qdr, qddr);
    for (i = 0; i < N; ++i) {
        okf = okf && fabs((double)(qr[i] - qf[i])) <= tol() && fabs((double)qdr[i]) <= tol() &&
              fabs((double)qddr[i]) <= tol();
    }
    FN(traj_eval)(&t, (real)7.0, qr, qdr, qddr);
    for (i = 0; i < N; ++i) {
        okhold = okhold && fabs((double)(qr[i] - qf[i])) <= tol() && qdr[i] == 0 && qddr[i] == 0;
    }
    FN(traj_eval)(&t, (real)1.0, qr, qdr, qddr);
    for (i = 0; i < N; ++i) {
        okmid = okmid && fabs((double)(qr[i] - (q0[i] + qf[i]) / 2)) <= tol() &&
                fabs((double)(qdr[i] - (real)1.875 * (qf[i] - q0[i]) / 2)) <= tol() &&
                fabs((double)qddr[i]) <= tol();
    }
    check(ok0, "trajectory starts at q0 at rest");
    check(okf, "trajectory reaches qf at T at rest");
    check(okhold, "trajectory holds qf after T");
    check(okmid, "trajectory is at the midpoint with peak speed 15/8 (qf-q0)/T at T/2");
    check(FN(traj_init)(&t, q0, qf, (real)0.0) != 0, "traj_init refuses T = 0");
    FN(traj_init_paper)(&t);
    FN(traj_eval)(&t, MAC(PAPER_T), qr, qdr, qddr);
    check(fabs((double)(qr[0] - FN(paper_qf)[0])) <= tol(), "paper preset reaches its final posture");
}

static void test_huge_finite_inputs(void);

static void test_fault_on_non_finite(void)
{
    FN(state) s;
    real q[N], qd[N], qr[N], qdr[N], qddr[N], tau[N], ei_before[N], G[N];
    volatile real zero = 0;
    real bad[3];
    int k, i, ok;
    bad[0] = (real)1.0 / zero;
    bad[1] = -(real)1.0 / zero;
    bad[2] = zero / zero;
    for (k = 0; k < 3; ++k) {
        FN(init)(&s);
        fill(q, (real)0.1, (real)0.05);
        fill(qd, (real)0.0, (real)0.1);
        fill(qr, (real)0.0, (real)0.0);
        fill(qdr, (real)0.0, (real)0.0);
        fill(qddr, (real)0.0, (real)0.0);
        check(FN(step)(&s, q, qd, qr, qdr, qddr, tau) == MAC(FAULT_NONE), "a finite step succeeds");
        for (i = 0; i < N; ++i) {
            ei_before[i] = s.ei[i];
        }
        qd[N - 1] = bad[k];
        check(FN(step)(&s, q, qd, qr, qdr, qddr, tau) == MAC(FAULT_INPUT), "non-finite input faults");
        check(s.fault == MAC(FAULT_INPUT), "the fault is recorded in the state");
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && s.ei[i] == ei_before[i] && finite(tau[i]);
        }
        check(ok, "a fault leaves the integral untouched and writes a finite torque");
        FN(gravity)(s.q_safe, G);
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && s.q_safe[i] == q[i];
        }
        check(ok, "the last good posture is the posture of the last good step");
        check(!all_zero(G), "gravity at that posture is not zero (so zero torque cannot pass)");
        clamp_to_limits(G);
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && tau[i] == G[i];
        }
        check(ok, "the safe torque is exactly the saturated gravity compensation at the last good posture");
        qd[N - 1] = 0;
        check(FN(step)(&s, q, qd, qr, qdr, qddr, tau) == MAC(FAULT_INPUT), "the fault is latched");
        FN(init)(&s);
        check(FN(step)(&s, q, qd, qr, qdr, qddr, tau) == MAC(FAULT_NONE), "init clears the fault");
    }
    test_huge_finite_inputs();
}

/* One step from init at q = qd = 0.1.., qr = qdr = qddr = 0 except joint 0's speeds. */
static int step_from_init(real qd0, real qdr0, real tau[])
{
    FN(state) s;
    real q[N], qd[N], qr[N], qdr[N], qddr[N];
    fill(q, (real)0.1, (real)0.05);
    fill(qd, (real)0.0, (real)0.1);
    fill(qr, (real)0.0, (real)0.0);
    fill(qdr, (real)0.0, (real)0.0);
    fill(qddr, (real)0.0, (real)0.0);
    qd[0] = qd0;
    qdr[0] = qdr0;
    FN(init)(&s);
    return FN(step)(&s, q, qd, qr, qdr, qddr, tau);
}

static void test_huge_finite_inputs(void)
{
    real tau[N];
    int is_float = sizeof(real) == sizeof(float);
    int code;
    /* qd0 = 1e30 with v = qd_r - a e - b ei ~ 0.1: tau ~ -(a M + r) 1e30, finite in both precisions */
    code = step_from_init((real)1e30, (real)0.0, tau);
    check(code == MAC(FAULT_NONE) && all_finite(tau), "qd = 1e30 is no fault and gives a finite torque");
#ifdef HAS_LIMITS
    check(tau[0] == -tau_max[0], "qd = 1e30 saturates joint 0 at its lower limit");
#else
    check(tau[0] < (real)-1e29, "qd = 1e30 gives a torque of order -1e30 on joint 0");
#endif
    /* qd0 = qd_r0 = 1e30: C(q, qd) v ~ 1e60, finite in double, an overflow (FAULT_RESULT) in float */
    code = step_from_init((real)1e30, (real)1e30, tau);
    check(code == (is_float ? MAC(FAULT_RESULT) : MAC(FAULT_NONE)),
          "qd = qd_r = 1e30: no fault in double, FAULT_RESULT in float");
    check(is_float ? all_zero(tau) : all_finite(tau),
          "qd = qd_r = 1e30: a finite torque in double, zero torque (no good step yet) in float");
    if (!is_float) { /* 1e200: C(q, qd) v overflows in double (FAULT_RESULT) */
        code = step_from_init((real)1e200, (real)1e200, tau);
        check(code == MAC(FAULT_RESULT), "qd = qd_r = 1e200 in double: FAULT_RESULT");
        check(all_zero(tau), "a fault before any good step gives exactly zero torque");
    }
}

static void test_saturation(void)
{
    FN(state) s;
    real q[N], qd[N], qr[N], qdr[N], qddr[N], tau[N], tau_law[N];
    int i, ok = 1, clamped = 0;
    FN(init)(&s);
    fill(q, (real)0.0, (real)0.0);
    fill(qd, (real)0.0, (real)0.0);
    fill(qr, (real)2.0, (real)0.0);
    fill(qdr, (real)0.0, (real)0.0);
    fill(qddr, (real)50.0, (real)0.0);
    FN(control_law)(q, qd, qr, qdr, qddr, s.ei, tau_law);
    check(FN(step)(&s, q, qd, qr, qdr, qddr, tau) == MAC(FAULT_NONE), "a large error is no fault");
    for (i = 0; i < N; ++i) {
        if (tau[i] != tau_law[i]) {
            ++clamped;
#ifdef HAS_LIMITS
            ok = ok && fabs((double)tau[i]) < fabs((double)tau_law[i]);
#endif
        }
    }
#ifdef HAS_LIMITS
    check(clamped > 0 && ok && s.saturated == clamped, "torques beyond the limits are clamped and counted");
#else
    check(clamped == 0, "without torque limits nothing is clamped");
#endif
}

int main(void)
{
    test_mass_matrix_symmetric();
    test_trajectory_boundaries();
    test_fault_on_non_finite();
    test_saturation();
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
