/* Accuracy of the generated <p>_sincos (a static helper, so this file includes the source) against
 * the double libm, on a fine grid, at every table-segment boundary, up to the reduction limit, beyond
 * it (libm path) and for non-finite input. Built by tests/test_codegen.py:
 *   cc -std=c89 -DHP=rm10 -DSOURCE='"rm10_hinf.c"' -DTOL=2.3e-16 -DLIMIT=65536.0 -I generated/rm10 \
 *      check_sincos.c -lm
 * Prints the worst absolute error and exits 1 if it exceeds TOL or a non-finite case is wrong. */
#include <stdio.h>
#include SOURCE

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define SINCOS CAT(HP, _sincos)
#define REAL CAT(HP, _real)

static double worst = 0.0;
static long checked = 0;

static void check(double x)
{
    REAL s, c, xr = (REAL)x;
    double es, ec;
    SINCOS(xr, &s, &c);
    es = fabs((double)s - sin((double)xr));
    ec = fabs((double)c - cos((double)xr));
    if (es > worst) worst = es;
    if (ec > worst) worst = ec;
    ++checked;
}

static int is_nan(double v)
{
    return v != v;
}

int main(void)
{
    const double pi = 3.14159265358979323846;
    double inf = 1e308 * 10.0, x, step;
    REAL s, c;
    long i;
    int bad = 0;
    for (i = -2000000L; i <= 2000000L; ++i) {
        check(8.0 * (double)i / 2000000.0); /* |x| <= 8 in steps of 4e-6 */
    }
    for (i = -200000L; i <= 200000L; ++i) {
        check(LIMIT * (double)i / 200000.0); /* the whole reduction range */
    }
    for (i = -4096L; i <= 4096L; ++i) {
        x = (double)i * pi / 64.0; /* segment midpoints and boundaries, where |r| is largest */
        step = x * 1e-15 + 1e-300;
        check(x);
        check(x + step);
        check(x - step);
    }
    check(LIMIT);
    check(-LIMIT);
    check(LIMIT * 1.5); /* libm path */
    check(-1e22);
    SINCOS((REAL)(inf - inf), &s, &c);
    bad |= !(is_nan((double)s) && is_nan((double)c));
    SINCOS((REAL)inf, &s, &c);
    bad |= !(is_nan((double)s) && is_nan((double)c));
    SINCOS((REAL)-inf, &s, &c);
    bad |= !(is_nan((double)s) && is_nan((double)c));
    printf("%ld points, worst absolute error %.3g (tolerance %.3g), non-finite %s\n", checked, worst,
           (double)TOL, bad ? "WRONG" : "ok");
    return (worst <= TOL && !bad) ? 0 : 1;
}
