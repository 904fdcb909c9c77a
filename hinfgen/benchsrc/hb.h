/*
 * hb.h -- shared part of the hinfgen benchmark harness (C99 and C++).
 *
 * One input file (written by hinfgen/bench.py) holds the robot, the gains and
 * the stored random states; hb_read() loads it. Every timed function is called
 * once per stored state in a batch; a batch is timed with clock_gettime
 * (CLOCK_MONOTONIC) and gives one sample of "ns per call" (batch time / states).
 * HB_TIME runs warm-up batches, then the measured ones.
 */
#ifndef HB_H
#define HB_H

#ifdef __cplusplus
extern "C" {
#endif

#define HB_MAX_DOF 16
#define HB_MAX_GAIN (HB_MAX_DOF * 3 * HB_MAX_DOF)

typedef struct {
    int kind;            /* 0 revolute, 1 prismatic */
    double rotation[9];  /* origin: parent link frame -> joint frame at q = 0, row-major */
    double position[3];
    double axis[3];      /* unit, in the joint frame */
    double mass;
    double com[3];       /* link frame */
    double inertia[9];   /* about the COM, link-frame axes, row-major */
    double armature;     /* drive armature, link side: added to M_ii */
} hb_joint;

typedef struct {
    int ndof;
    double gravity[3];
    hb_joint joint[HB_MAX_DOF];
    /* tau = M (qddr - Ka x) + C (qd - Kv x) + G - Ku x,  x = [ed; e; ei], n x 3n row-major */
    double ka[HB_MAX_GAIN], kv[HB_MAX_GAIN], ku[HB_MAX_GAIN];
    int scalar;          /* 1: particular case, Ka = [aI bI 0], Kv = [I aI bI], Ku = r [I aI bI] */
    double a, b, r;
    int nstates;         /* stored states, each q qd qr qdr qddr ei (6 n numbers) */
    double *states;
    int batches;         /* measured batches per timed function, in all */
    int rounds;          /* the batches are taken in this many rounds, every function in turn */
    int warmup;          /* batches run before measuring (first round only) */
    int ncheck;          /* states written to the check file */
} hb_input;

typedef struct {
    double median, p10, p90, mean, min;
    int samples;
} hb_stats;

int hb_read(const char *path, hb_input *in);          /* 0 on success; prints the problem otherwise */
double hb_now_ns(void);
void hb_stats_of(double *samples, int count, hb_stats *out);  /* sorts samples */
void hb_print(const char *name, double *samples, int count);  /* "time NAME median p10 p90 mean min n" */
void hb_print_vector(void *file, const char *tag, int k, const double *v, int count);

/* A timed function: fills in->batches samples (ns per call), returns 0 or a fault code. */
typedef int (*hb_timer)(const hb_input *in, double *samples);
typedef struct {
    const char *name;
    hb_timer run;
    double *samples;
} hb_case;
/* Run the cases interleaved, round by round (so that a change of machine load hits all of them
 * alike), then print one "time" line per case. Returns 0 or the first nonzero timer result. */
int hb_run_cases(const hb_input *in, hb_case *cases, int count);

/* Implemented per robot by the generated glue (glue.c.in). */
const char *hb_prefix(void);
int hb_ndof(void);
void hb_control_law(const double *q, const double *qd, const double *qr, const double *qdr,
                    const double *qddr, const double *ei, double *tau);
int hb_time_control_law(const hb_input *in, double *samples);  /* 0 on success */
int hb_time_step(const hb_input *in, double *samples);

/* state k of the input: q, qd, qr, qdr, qddr, ei */
#define HB_STATE(in, k) ((in)->states + (long)(k) * 6 * (in)->ndof)

/* Time BODY once per stored state, batch by batch. Inside BODY, q qd qr qdr qddr ei point
 * into the current state. samples must hold in->batches doubles. */
#define HB_TIME(in, samples, BODY)                                                        \
    do {                                                                                  \
        int hb_rep, hb_k;                                                                 \
        const int hb_n = (in)->ndof;                                                      \
        for (hb_rep = -(in)->warmup; hb_rep < (in)->batches; ++hb_rep) {                  \
            double hb_t0 = hb_now_ns(), hb_t1;                                            \
            for (hb_k = 0; hb_k < (in)->nstates; ++hb_k) {                                \
                const double *q = HB_STATE(in, hb_k);                                     \
                const double *qd = q + hb_n, *qr = q + 2 * hb_n, *qdr = q + 3 * hb_n;     \
                const double *qddr = q + 4 * hb_n, *ei = q + 5 * hb_n;                    \
                (void)qd; (void)qr; (void)qdr; (void)qddr; (void)ei;                      \
                BODY                                                                      \
            }                                                                             \
            hb_t1 = hb_now_ns();                                                          \
            if (hb_rep >= 0) {                                                            \
                (samples)[hb_rep] = (hb_t1 - hb_t0) / (in)->nstates;                      \
            }                                                                             \
        }                                                                                 \
    } while (0)

#ifdef __cplusplus
}
#endif

#endif /* HB_H */
