/*
 * One closed-loop run in one C call: the generated controller's <p>_step at every sample against the
 * plant of eq. (6) with friction, integrated by RK4 sub-steps (hinfgen/sim/fastloop.py builds it).
 *
 * The same loop as hinfgen/sim/loop.py (run_law) and plant.py (Integrator, Karnopp stick/slip), step
 * for step, so the two agree to rounding: measurement (q + encoder noise, taken `delay` whole samples
 * earlier), <p>_step, the command through the drives' dead zone, held during the sample, `substeps`
 * classical RK4 steps with the Coulomb (Stribeck) torque of the stick/slip mode. The plant's M and
 * V + G come from the CasADi graph of paramplant.py (plant_terms), parametric in the inertial data.
 * The glue header (hfl_glue.h, written by fastloop.py) names the controller's functions and HFL_N.
 */
#include <math.h>
#include <string.h>
#include "hfl_glue.h"

typedef struct {
    int steps;              /* sample intervals: samples at k dt, k = 0 .. steps */
    int substeps;           /* RK4 steps per sample */
    int delay;              /* whole samples of measurement delay */
    int friction;           /* 0: no friction model at all (no dead zone either) */
    double dt, v_stick;
    const double *phi;      /* paramplant.parameters of the plant robot */
    const double *fv, *fc_pos, *fc_neg, *fs, *vs, *dead;  /* per joint, friction.Friction */
    const double *q0;       /* plant's initial posture (at rest) */
    const double *ref;      /* (steps + 1) x 3n: q_r, qd_r, qdd_r at each sample */
    const double *noise;    /* (steps + 1) x n added to the measured q, or NULL */
    const double *external; /* steps x substeps x n extra joint torque d_tau, or NULL */
} hfl_input;

typedef struct {
    double *q, *qd, *tau;   /* (steps + 1) x n: true state at the sample, command applied after it */
    int *code;              /* <p>_step's return code */
    int *held;              /* (steps + 1) x n: joint held by friction (qd == 0 exactly) */
    int rows;               /* samples recorded (steps + 1, or fewer when the state left the bounds) */
    int diverged;           /* 1: stopped because the state was non-finite or |q|, |qd| >= HFL_DIVERGED */
    int refined;            /* samples redone one sub-step at a time (plant.Integrator.refined_samples) */
} hfl_output;

#define HFL_DIVERGED 1e4

typedef struct {
    const hfl_input *in;
    int dry[HFL_N];
    int any_dry;
    double signs[HFL_N];
    int memo_valid;         /* the last plant_terms call, reused for the same (q, qd) (stick/slip, then RK4) */
    double memo_q[HFL_N], memo_qd[HFL_N], memo_M[HFL_N * HFL_N], memo_bias[HFL_N];
    long long iw[HFL_SZ_IW > 0 ? HFL_SZ_IW : 1];
    double w[HFL_SZ_W > 0 ? HFL_SZ_W : 1];
} hfl_plant;

static double hfl_sign(double x)
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

static void hfl_terms(hfl_plant *p, const double q[], const double qd[], double M[], double bias[])
{
    const double *arg[3];
    double *res[2];
    if (p->memo_valid && memcmp(q, p->memo_q, sizeof p->memo_q) == 0 && memcmp(qd, p->memo_qd, sizeof p->memo_qd) == 0) {
        memcpy(M, p->memo_M, sizeof p->memo_M);
        memcpy(bias, p->memo_bias, sizeof p->memo_bias);
        return;
    }
    arg[0] = q;
    arg[1] = qd;
    arg[2] = p->in->phi;
    res[0] = M;
    res[1] = bias;
    plant_terms(arg, res, p->iw, p->w, 0);
    memcpy(p->memo_q, q, sizeof p->memo_q);
    memcpy(p->memo_qd, qd, sizeof p->memo_qd);
    memcpy(p->memo_M, M, sizeof p->memo_M);
    memcpy(p->memo_bias, bias, sizeof p->memo_bias);
    p->memo_valid = 1;
}

/* Solve (D M D + diag(1 - mask)) x = mask * r (D = diag(mask)) by Cholesky; joints with mask 0 get 0. */
static void hfl_masked_solve(const double M[], const double mask[], const double r[], double x[])
{
    double L[HFL_N * HFL_N], y[HFL_N], s;
    int i, j, k;
    for (j = 0; j < HFL_N; ++j) {
        for (i = j; i < HFL_N; ++i) {
            s = mask[i] * mask[j] * M[i * HFL_N + j] + (i == j ? 1.0 - mask[i] : 0.0);
            for (k = 0; k < j; ++k) {
                s -= L[i * HFL_N + k] * L[j * HFL_N + k];
            }
            L[i * HFL_N + j] = (i == j) ? sqrt(s) : s / L[j * HFL_N + j];
        }
    }
    for (i = 0; i < HFL_N; ++i) {
        s = mask[i] * r[i];
        for (k = 0; k < i; ++k) {
            s -= L[i * HFL_N + k] * y[k];
        }
        y[i] = s / L[i * HFL_N + i];
    }
    for (i = HFL_N - 1; i >= 0; --i) {
        s = y[i];
        for (k = i + 1; k < HFL_N; ++k) {
            s -= L[k * HFL_N + i] * x[k];
        }
        x[i] = mask[i] * (s / L[i * HFL_N + i]);
    }
}

/* q̈ = mask * (D M D + diag(1 - mask))^-1 mask (u - Fv q̇ - V - G)  (plant.Plant's accel) */
static void hfl_accel(hfl_plant *p, const double q[], const double qd[], const double u[], const double mask[],
                      double qdd[])
{
    double M[HFL_N * HFL_N], bias[HFL_N], r[HFL_N];
    int i;
    hfl_terms(p, q, qd, M, bias);
    for (i = 0; i < HFL_N; ++i) {
        r[i] = u[i] - p->in->fv[i] * qd[i] - bias[i];
    }
    hfl_masked_solve(M, mask, r, qdd);
}

/* One classical RK4 step of length h with u and mask held (plant.Plant.rk4). */
static void hfl_rk4(hfl_plant *p, double q[], double qd[], const double u[], const double mask[], double h)
{
    double k1[HFL_N], k2[HFL_N], k3[HFL_N], k4[HFL_N], a[HFL_N], b[HFL_N];
    int i;
    hfl_accel(p, q, qd, u, mask, k1);
    for (i = 0; i < HFL_N; ++i) {
        a[i] = q[i] + h / 2 * qd[i];
        b[i] = qd[i] + h / 2 * k1[i];
    }
    hfl_accel(p, a, b, u, mask, k2);
    for (i = 0; i < HFL_N; ++i) {
        a[i] = q[i] + h / 2 * qd[i] + h * h / 4 * k1[i];
        b[i] = qd[i] + h / 2 * k2[i];
    }
    hfl_accel(p, a, b, u, mask, k3);
    for (i = 0; i < HFL_N; ++i) {
        a[i] = q[i] + h * qd[i] + h * h / 2 * k2[i];
        b[i] = qd[i] + h * k3[i];
    }
    hfl_accel(p, a, b, u, mask, k4);
    for (i = 0; i < HFL_N; ++i) {
        q[i] = q[i] + h * qd[i] + h * h / 6 * (k1[i] + k2[i] + k3[i]);
        qd[i] = qd[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
}

/* Coulomb (+ Stribeck) torque of joints moving in direction signs (friction.Friction.kinetic). */
static void hfl_kinetic(const hfl_plant *p, const double signs[], const double qd[], double out[])
{
    const hfl_input *in = p->in;
    double level, x;
    int i;
    for (i = 0; i < HFL_N; ++i) {
        level = signs[i] > 0 ? in->fc_pos[i] : in->fc_neg[i];
        if (in->vs[i] > 0) {
            x = qd[i] / in->vs[i];
            level = level + (in->fs[i] - level) * exp(-(x * x));
        }
        out[i] = -level * signs[i];
    }
}

/* Karnopp stick/slip at one instant (plant.Integrator.modes): mask, signs and q̇ with stuck joints at 0. */
static void hfl_modes(hfl_plant *p, const double q[], const double qd[], const double drive[],
                      const double signs_prev[], double mask[], double signs[], double qd_out[])
{
    const hfl_input *in = p->in;
    double vel_sign[HFL_N], release[HFL_N], qd_held[HFL_N], M[HFL_N * HFL_N], bias[HFL_N];
    double kin[HFL_N], u[HFL_N], qdd[HFL_N], free_mask[HFL_N], need, ratio, best;
    int candidates[HFL_N], stuck[HFL_N], i, j, any = 0, worst;
    for (i = 0; i < HFL_N; ++i) {
        vel_sign[i] = hfl_sign(qd[i]);
        candidates[i] = p->dry[i] && (fabs(qd[i]) <= in->v_stick || (signs_prev[i] != 0 && vel_sign[i] != signs_prev[i]));
        any |= candidates[i];
        stuck[i] = candidates[i];
        release[i] = 0.0;
    }
    if (!any) {
        for (i = 0; i < HFL_N; ++i) {
            mask[i] = 1.0;
            signs[i] = p->dry[i] ? vel_sign[i] : 0.0;
            qd_out[i] = qd[i];
        }
        return;
    }
    for (;;) {
        any = 0;
        for (i = 0; i < HFL_N; ++i) {
            any |= stuck[i];
        }
        if (!any) {
            break;
        }
        for (i = 0; i < HFL_N; ++i) {
            qd_held[i] = stuck[i] ? 0.0 : qd[i];
            signs[i] = stuck[i] ? 0.0 : (candidates[i] ? release[i] : vel_sign[i]);
            free_mask[i] = stuck[i] ? 0.0 : 1.0;
        }
        hfl_terms(p, q, qd_held, M, bias);
        hfl_kinetic(p, signs, qd_held, kin);
        for (i = 0; i < HFL_N; ++i) {
            u[i] = drive[i] + kin[i] - in->fv[i] * qd_held[i] - bias[i];
        }
        hfl_masked_solve(M, free_mask, u, qdd);
        worst = -1;
        best = -1.0;
        for (i = 0; i < HFL_N; ++i) {
            if (!stuck[i]) {
                continue;
            }
            need = 0.0;
            for (j = 0; j < HFL_N; ++j) {
                need += M[i * HFL_N + j] * qdd[j];
            }
            need = need + bias[i] - drive[i];
            ratio = fabs(need) > 0 ? fabs(need) / in->fs[i] : 0.0;
            if (ratio > best) {
                best = ratio;
                worst = i;
                release[i] = -hfl_sign(need);
            }
        }
        if (best <= 1.0) {
            break;
        }
        stuck[worst] = 0;
        for (i = 0; i < HFL_N; ++i) { /* only the joint that broke away keeps its release direction */
            if (stuck[i]) {
                release[i] = 0.0;
            }
        }
    }
    for (i = 0; i < HFL_N; ++i) {
        signs[i] = stuck[i] ? 0.0 : (candidates[i] ? release[i] : vel_sign[i]);
        if (!p->dry[i]) {
            signs[i] = vel_sign[i];
        }
        mask[i] = stuck[i] ? 0.0 : 1.0;
        qd_out[i] = stuck[i] ? 0.0 : qd[i];
    }
}

/* The state after one sample; drive is substeps x n (plant.Integrator.advance). */
static void hfl_advance(hfl_plant *p, double q[], double qd[], const double drive[], int *refined)
{
    const hfl_input *in = p->in;
    const int m = in->substeps;
    const double h = in->dt / m;
    double mask[HFL_N], signs[HFL_N], qd_m[HFL_N], kin[HFL_N], u[HFL_N], q1[HFL_N], qd1[HFL_N];
    int i, s, all_free = 1, none_free = 1, constant = 1, slow = 0, ok = 1;
    if (!p->any_dry) {
        for (i = 0; i < HFL_N; ++i) {
            mask[i] = 1.0;
        }
        for (s = 0; s < m; ++s) {
            hfl_rk4(p, q, qd, drive + s * HFL_N, mask, h);
        }
        return;
    }
    hfl_modes(p, q, qd, drive, p->signs, mask, signs, qd_m);
    for (i = 0; i < HFL_N; ++i) {
        all_free &= mask[i] != 0.0;
        none_free &= mask[i] == 0.0;
        slow |= in->vs[i] > 0 && signs[i] != 0 && fabs(qd_m[i]) < HFL_STRIBECK_RANGE * in->vs[i];
    }
    for (s = 1; s < m; ++s) {
        for (i = 0; i < HFL_N; ++i) {
            constant &= drive[s * HFL_N + i] == drive[i];
        }
    }
    if (none_free && constant) { /* every joint held by a constant torque: at rest */
        memcpy(p->signs, signs, sizeof signs);
        memcpy(qd, qd_m, sizeof qd_m);
        return;
    }
    if (all_free && !slow) {
        memcpy(q1, q, sizeof q1);
        memcpy(qd1, qd_m, sizeof qd1);
        hfl_kinetic(p, signs, qd_m, kin);
        for (s = 0; s < m; ++s) {
            for (i = 0; i < HFL_N; ++i) {
                u[i] = drive[s * HFL_N + i] + kin[i];
            }
            hfl_rk4(p, q1, qd1, u, mask, h);
        }
        for (i = 0; i < HFL_N; ++i) {
            if (p->dry[i] && signs[i] != 0 && hfl_sign(qd1[i]) != signs[i]) {
                ok = 0;
            }
            if (p->dry[i] && !(fabs(qd1[i]) > in->v_stick)) {
                ok = 0;
            }
        }
        if (ok) {
            memcpy(p->signs, signs, sizeof signs);
            memcpy(q, q1, sizeof q1);
            memcpy(qd, qd1, sizeof qd1);
            return;
        }
    }
    ++*refined;
    for (s = 0; s < m; ++s) {
        hfl_modes(p, q, qd, drive + s * HFL_N, p->signs, mask, signs, qd_m);
        hfl_kinetic(p, signs, qd_m, kin);
        for (i = 0; i < HFL_N; ++i) {
            u[i] = drive[s * HFL_N + i] + kin[i];
        }
        memcpy(qd, qd_m, sizeof qd_m);
        hfl_rk4(p, q, qd, u, mask, h);
        memcpy(p->signs, signs, sizeof signs);
    }
}

int hfl_run(const hfl_input *in, hfl_output *out)
{
    hfl_plant plant;
    hfl_state ctrl;
    hfl_real qm[HFL_N], qdm[HFL_N], qr[HFL_N], qdr[HFL_N], qddr[HFL_N], tau[HFL_N];
    double q[HFL_N], qd[HFL_N], drive[HFL_MAX_SUBSTEPS * HFL_N], u, mag;
    const int rows = in->steps + 1, m = in->substeps;
    int i, k, s, src;
    if (m < 1 || m > HFL_MAX_SUBSTEPS || in->delay < 0) {
        return -1;
    }
    memset(&plant, 0, sizeof plant);
    plant.in = in;
    for (i = 0; i < HFL_N; ++i) {
        plant.dry[i] = in->friction && (in->fc_pos[i] > 0 || in->fc_neg[i] > 0 || in->fs[i] > 0);
        plant.any_dry |= plant.dry[i];
        q[i] = in->q0[i];
        qd[i] = 0.0;
    }
    hfl_ctrl_init(&ctrl);
    out->rows = rows;
    out->diverged = 0;
    out->refined = 0;
    for (k = 0; k < rows; ++k) {
        for (i = 0; i < HFL_N; ++i) { /* the measurement of this sample, kept for `delay` samples */
            out->q[k * HFL_N + i] = q[i];
            out->qd[k * HFL_N + i] = qd[i];
            out->held[k * HFL_N + i] = qd[i] == 0.0;
        }
        src = k - in->delay < 0 ? 0 : k - in->delay;
        for (i = 0; i < HFL_N; ++i) {
            qm[i] = (hfl_real)(out->q[src * HFL_N + i] + (in->noise ? in->noise[src * HFL_N + i] : 0.0));
            qdm[i] = (hfl_real)out->qd[src * HFL_N + i];
            qr[i] = (hfl_real)in->ref[k * 3 * HFL_N + i];
            qdr[i] = (hfl_real)in->ref[k * 3 * HFL_N + HFL_N + i];
            qddr[i] = (hfl_real)in->ref[k * 3 * HFL_N + 2 * HFL_N + i];
        }
        out->code[k] = hfl_ctrl_step(&ctrl, qm, qdm, qr, qdr, qddr, tau);
        for (i = 0; i < HFL_N; ++i) {
            out->tau[k * HFL_N + i] = (double)tau[i];
        }
        if (k == in->steps) {
            break;
        }
        for (s = 0; s < m; ++s) {
            for (i = 0; i < HFL_N; ++i) {
                u = (double)tau[i];
                if (in->friction) { /* the drives' dead zone: sign(u) max(|u| - w, 0) */
                    mag = fabs(u) - in->dead[i];
                    u = hfl_sign(u) * (mag > 0.0 ? mag : 0.0);
                }
                drive[s * HFL_N + i] = u + (in->external ? in->external[(k * m + s) * HFL_N + i] : 0.0);
            }
        }
        hfl_advance(&plant, q, qd, drive, &out->refined);
        for (i = 0; i < HFL_N; ++i) {
            if (!(fabs(q[i]) < HFL_DIVERGED && fabs(qd[i]) < HFL_DIVERGED)) { /* also catches NaN */
                out->rows = k + 1;
                out->diverged = 1;
                return 0;
            }
        }
    }
    return 0;
}

/* ---- continuous time: the generated <p>_control_law at every RK4 stage (no hold, no saturation) ---- */

typedef struct {
    int steps;              /* RK4 steps of length h */
    int steps_per_piece;    /* d_tau is constant over this many steps, piece after piece */
    int pieces;             /* then 0 */
    double h;
    const double *phi;      /* the plant (paramplant.parameters) */
    const double *q_start;  /* reference start and end posture, quintic over traj_time */
    const double *q_end;
    double traj_time;
    const double *Z;        /* 3n x 3n row-major: |z|^2 = x^T Z x, x = [qd - qd_r; q - q_r; ei] */
    const double *d;        /* pieces x n: d_tau of each piece */
} hfl_cont_input;

typedef struct {
    double z2, d2;          /* integral of |z|^2 and of |d_tau|^2 (quadrature inside the RK4) */
    double x_end[3 * HFL_N];
    int diverged;
} hfl_cont_output;

typedef struct {
    hfl_plant *plant;
    const hfl_cont_input *in;
    hfl_traj traj;
} hfl_cont;

/* One stage: q̈, ė (= e, the derivative of ei), |z|^2, and x. */
static void hfl_stage(hfl_cont *c, double t, const double q[], const double qd[], const double ei[],
                      const double d[], double qdd[], double e_out[], double *z2, double x[])
{
    hfl_real rq[HFL_N], rqd[HFL_N], qr[HFL_N], qdr[HFL_N], qddr[HFL_N], rei[HFL_N], tau[HFL_N];
    double u[HFL_N], mask[HFL_N], s;
    int i, j;
    hfl_traj_eval(&c->traj, (hfl_real)t, qr, qdr, qddr);
    for (i = 0; i < HFL_N; ++i) {
        rq[i] = (hfl_real)q[i];
        rqd[i] = (hfl_real)qd[i];
        rei[i] = (hfl_real)ei[i];
        mask[i] = 1.0;
    }
    hfl_control_law(rq, rqd, qr, qdr, qddr, rei, tau);
    for (i = 0; i < HFL_N; ++i) {
        u[i] = (double)tau[i] + d[i];
        x[i] = qd[i] - (double)qdr[i];
        x[HFL_N + i] = q[i] - (double)qr[i];
        x[2 * HFL_N + i] = ei[i];
        e_out[i] = x[HFL_N + i];
    }
    hfl_accel(c->plant, q, qd, u, mask, qdd);
    s = 0.0;
    for (i = 0; i < 3 * HFL_N; ++i) {
        for (j = 0; j < 3 * HFL_N; ++j) {
            s += x[i] * c->in->Z[i * 3 * HFL_N + j] * x[j];
        }
    }
    *z2 = s;
}

int hfl_run_continuous(const hfl_cont_input *in, hfl_cont_output *out)
{
    hfl_plant plant;
    hfl_input local;
    hfl_cont c;
    hfl_real q0[HFL_N], qf[HFL_N];
    double zero[HFL_N];
    double q[HFL_N], qd[HFL_N], ei[HFL_N], d[HFL_N], dd;
    double a1[HFL_N], a2[HFL_N], a3[HFL_N], a4[HFL_N], e1[HFL_N], e2[HFL_N], e3[HFL_N], e4[HFL_N];
    double pq[HFL_N], pv[HFL_N], pe[HFL_N], x[3 * HFL_N], z1, z2, z3, z4, t;
    const double h = in->h;
    int i, k, piece;
    memset(&plant, 0, sizeof plant);
    c.plant = &plant;
    c.in = in;
    for (i = 0; i < HFL_N; ++i) {
        q0[i] = (hfl_real)in->q_start[i];
        qf[i] = (hfl_real)in->q_end[i];
    }
    if (hfl_traj_init(&c.traj, q0, qf, (hfl_real)in->traj_time) != 0 || in->steps_per_piece < 1) {
        return -1;
    }
    memset(&local, 0, sizeof local); /* hfl_accel reads only phi and fv (no friction) */
    memset(zero, 0, sizeof zero);
    local.phi = in->phi;
    local.fv = zero;
    plant.in = &local;
    out->z2 = 0.0;
    out->d2 = 0.0;
    out->diverged = 0;
    for (i = 0; i < HFL_N; ++i) {
        q[i] = in->q_start[i];
        qd[i] = 0.0;
        ei[i] = 0.0;
    }
    for (k = 0; k < in->steps; ++k) {
        t = k * h;
        piece = k / in->steps_per_piece;
        dd = 0.0;
        for (i = 0; i < HFL_N; ++i) {
            d[i] = piece < in->pieces ? in->d[piece * HFL_N + i] : 0.0;
            dd += d[i] * d[i];
        }
        hfl_stage(&c, t, q, qd, ei, d, a1, e1, &z1, x);
        for (i = 0; i < HFL_N; ++i) {
            pq[i] = q[i] + h / 2 * qd[i];
            pv[i] = qd[i] + h / 2 * a1[i];
            pe[i] = ei[i] + h / 2 * e1[i];
        }
        hfl_stage(&c, t + h / 2, pq, pv, pe, d, a2, e2, &z2, x);
        for (i = 0; i < HFL_N; ++i) {
            pq[i] = q[i] + h / 2 * (qd[i] + h / 2 * a1[i]);
            pv[i] = qd[i] + h / 2 * a2[i];
            pe[i] = ei[i] + h / 2 * e2[i];
        }
        hfl_stage(&c, t + h / 2, pq, pv, pe, d, a3, e3, &z3, x);
        for (i = 0; i < HFL_N; ++i) {
            pq[i] = q[i] + h * (qd[i] + h / 2 * a2[i]);
            pv[i] = qd[i] + h * a3[i];
            pe[i] = ei[i] + h * e3[i];
        }
        hfl_stage(&c, t + h, pq, pv, pe, d, a4, e4, &z4, x);
        for (i = 0; i < HFL_N; ++i) {
            q[i] = q[i] + h * qd[i] + h * h / 6 * (a1[i] + a2[i] + a3[i]);
            qd[i] = qd[i] + h / 6 * (a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]);
            ei[i] = ei[i] + h / 6 * (e1[i] + 2 * e2[i] + 2 * e3[i] + e4[i]);
            if (!(fabs(q[i]) < HFL_DIVERGED && fabs(qd[i]) < HFL_DIVERGED)) {
                out->diverged = 1;
                return 0;
            }
        }
        out->z2 += h / 6 * (z1 + 2 * z2 + 2 * z3 + z4);
        out->d2 += h * dd;
    }
    hfl_stage(&c, in->steps * h, q, qd, ei, d, a1, e1, &z1, out->x_end);
    return 0;
}
