/*
 * stepbench.c -- the instruction-count program of hinfgen's Cortex-M budget (hinfgen/targets/budget.py).
 *
 * Built bare metal with the generated start-up and memory map of a Cortex-M target:
 *   arm-none-eabi-gcc <core flags> -std=c99 -O2 -DHP=rm10 -DHPU=RM10 -I <dir> stepbench.c
 *       <dir>/rm10_cortexm_startup.c -T <dir>/rm10_cortexm.ld --specs=rdimon.specs -nostartfiles -lm
 * and run under qemu-system-arm with the insncount plugin, whose marker is hinfgen_mark. The
 * controller source is included, so its static sin/cos can be called alone; everything else is the
 * code of <p>_hinf.c as compiled on its own. Pairs of marks, in order:
 *   1, 2  hinfgen_probe_loop(10), 3 hand-counted instructions plus 2 per iteration: 23
 *   3     hinfgen_probe_loop(1000): 2003          (the plugin's own check)
 *   4     two marks in a row: the cost of a mark, subtracted from every pair below
 *   5     one <p>_sincos of a joint angle (skipped with 0 instructions when there is none)
 *   6     <p>_control_law
 *   7     <p>_step after <p>_init, no joint saturated
 *   8     <p>_step after <p>_init, every joint saturated (qdd_r far beyond the torque limits)
 * Printed: the return code and the saturated-joint count of the two steps.
 */
#include <stdio.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define STR_(a) #a
#define STR(a) STR_(a)
#define FN(name) CAT(HP, CAT(_, name))
#define MAC(name) CAT(HPU, CAT(_, name))
#define SOURCE(p, f) STR(CAT(p, f))

#include SOURCE(HP, _hinf.c)

#define N MAC(NDOF)
typedef FN(real) real;

void hinfgen_mark(void);
void hinfgen_probe_loop(unsigned long n);

/* The marker, and a loop of a known instruction count: from the first mark (its bx lr) to the
 * second, movs + 2 n (subs, bne) + bl = 2 n + 3 instructions. */
__asm__(
    "    .text\n"
    "    .syntax unified\n"
    "    .thumb\n"
    "    .global hinfgen_mark\n"
    "    .thumb_func\n"
    "hinfgen_mark:\n"
    "    bx lr\n"
    "    .global hinfgen_probe_loop\n"
    "    .thumb_func\n"
    "hinfgen_probe_loop:\n"
    "    push {r4, lr}\n"
    "    mov r4, r0\n"
    "    bl hinfgen_mark\n"
    "    movs r1, r4\n"
    "1:  subs r1, r1, #1\n"
    "    bne 1b\n"
    "    bl hinfgen_mark\n"
    "    pop {r4, pc}\n");

real q[N], qd[N], qr[N], qdr[N], qddr[N], ei[N], tau[N];
volatile real angle = (real)0.7;
real sin_out, cos_out;
FN(state) state;

int main(void)
{
    int i, code_normal, code_saturated, saturated_normal, saturated_saturated;
    hinfgen_probe_loop(10UL);
    hinfgen_probe_loop(1000UL);
    hinfgen_mark();
    hinfgen_mark();
    for (i = 0; i < N; ++i) {
        q[i] = (real)(0.1 * (i + 1));
        qd[i] = (real)0.05;
        qr[i] = q[i] + (real)0.01;
        qdr[i] = (real)0.0;
        qddr[i] = (real)0.1;
        ei[i] = (real)0.001;
    }
    hinfgen_mark();
#if defined(HINFGEN_HAS_SINCOS)
    FN(sincos)(angle, &sin_out, &cos_out);
#endif
    hinfgen_mark();
    hinfgen_mark();
    FN(control_law)(q, qd, qr, qdr, qddr, ei, tau);
    hinfgen_mark();
    FN(init)(&state);
    hinfgen_mark();
    code_normal = FN(step)(&state, q, qd, qr, qdr, qddr, tau);
    hinfgen_mark();
    saturated_normal = state.saturated;
    for (i = 0; i < N; ++i) {
        qddr[i] = (real)1.0e6;
    }
    FN(init)(&state);
    hinfgen_mark();
    code_saturated = FN(step)(&state, q, qd, qr, qdr, qddr, tau);
    hinfgen_mark();
    saturated_saturated = state.saturated;
    printf("stepbench %d %d %d %d %d\n", N, code_normal, saturated_normal, code_saturated, saturated_saturated);
    return 0;
}
