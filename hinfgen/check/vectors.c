/*
 * vectors.c -- run test vectors through a generated controller; the driver of `hinfgen verify`.
 *
 * Built once per controller, natively, under sanitizers or cross-compiled (hinfgen/cross.py):
 *   cc -std=c89 -pedantic -DHP=rm10 -DHPU=RM10 -I <dir> vectors.c <dir>/rm10_hinf.c -lm
 *
 * Text in, text out, so the vectors cross any byte order unchanged: numbers are written with
 * %.17g (exact for double and for float), "nan" and "inf" are accepted. The whole protocol:
 *
 * stdin:   hinfgen-vectors 1 <ndof> <nstates> <nsteps>
 *          nstates records  q qd qr qdr qddr ei   (6 ndof numbers)
 *          nsteps records   q qd qr qdr qddr      (5 ndof numbers)
 * stdout:  hinfgen-results 1 <ndof> <nstates> <nsteps>
 *          one line per state: S M[ndof*ndof] C[ndof*ndof] G[ndof] tau[ndof]
 *              (M and C row-major, tau from <p>_control_law with the given ei)
 *          one line per step:  T code saturated tau[ndof] ei[ndof]
 *              (consecutive <p>_step calls on one state after <p>_init; ei after the step)
 *
 * Inputs are read as double and converted to <p>_real; for a float controller the caller sends
 * float values, so the conversion is exact. Exit status 0, or 2 on malformed input.
 * With -DHINFGEN_VECTORS_FILE="name" the input is read from that file instead of stdin (a bare-metal
 * build under QEMU, whose semihosting opens the file on the host).
 */
#include <stdio.h>
#include <string.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define STR_(a) #a
#define STR(a) STR_(a)
#define FN(name) CAT(HP, CAT(_, name))
#define MAC(name) CAT(HPU, CAT(_, name))
#define HEADER(p, f) STR(CAT(p, f))

#include HEADER(HP, _hinf.h)

#define N MAC(NDOF)
typedef FN(real) real;

static int read_vector(real x[], int n)
{
    int i;
    double v;
    for (i = 0; i < n; ++i) {
        if (scanf("%lf", &v) != 1) {
            return 0;
        }
        x[i] = (real)v;
    }
    return 1;
}

static void write_vector(const real x[], int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        printf(" %.17g", (double)x[i]);
    }
}

static int fail(const char *what, long index)
{
    fprintf(stderr, "vectors: malformed input: %s (record %ld)\n", what, index);
    return 2;
}

int main(void)
{
    char magic[32];
    int version, ndof;
    long nstates, nsteps, k;
    real q[N], qd[N], qr[N], qdr[N], qddr[N], ei[N], tau[N], G[N], M[N * N], C[N * N];
    FN(state) state;

#if defined(HINFGEN_VECTORS_FILE)
    if (freopen(HINFGEN_VECTORS_FILE, "r", stdin) == NULL) {
        fprintf(stderr, "vectors: cannot open %s\n", HINFGEN_VECTORS_FILE);
        return 2;
    }
#endif
    if (scanf("%31s %d %d %ld %ld", magic, &version, &ndof, &nstates, &nsteps) != 5 ||
        strcmp(magic, "hinfgen-vectors") != 0 || version != 1 || nstates < 0 || nsteps < 0) {
        return fail("header", 0L);
    }
    if (ndof != N) {
        fprintf(stderr, "vectors: the input has %d joints, the controller %d\n", ndof, N);
        return 2;
    }
    printf("hinfgen-results 1 %d %ld %ld\n", ndof, nstates, nsteps);
    for (k = 0; k < nstates; ++k) {
        if (!(read_vector(q, N) && read_vector(qd, N) && read_vector(qr, N) && read_vector(qdr, N) &&
              read_vector(qddr, N) && read_vector(ei, N))) {
            return fail("state", k);
        }
        FN(mass_matrix)(q, M);
        FN(coriolis_matrix)(q, qd, C);
        FN(gravity)(q, G);
        FN(control_law)(q, qd, qr, qdr, qddr, ei, tau);
        printf("S");
        write_vector(M, N * N);
        write_vector(C, N * N);
        write_vector(G, N);
        write_vector(tau, N);
        printf("\n");
    }
    FN(init)(&state);
    for (k = 0; k < nsteps; ++k) {
        int code;
        if (!(read_vector(q, N) && read_vector(qd, N) && read_vector(qr, N) && read_vector(qdr, N) &&
              read_vector(qddr, N))) {
            return fail("step", k);
        }
        code = FN(step)(&state, q, qd, qr, qdr, qddr, tau);
        printf("T %d %d", code, state.saturated);
        write_vector(tau, N);
        write_vector(state.ei, N);
        printf("\n");
    }
    return fflush(stdout) == 0 ? 0 : 2;
}
