/*
 * TEST DOUBLE of the DS1103 RTLib, for the host test of a generated DS1103 application -- not
 * dSPACE's library, and never linked into anything but tests/test_targets.py's test program.
 *
 * It gives definitions to the declarations of the generated ds1103_rtlib_decl.h (encoders, DACs,
 * timer, interrupt status, host services), so that the generated <p>_ds1103_main.c and
 * <p>_board_ds1103.c link and run unchanged on the host:
 *   cc -std=c89 -DHINFGEN_HOST_CHECK -DHP=rm10 -DHPU=RM10 -DLINES_PER_UNIT="{...}" -DFULL_SCALE="{...}"
 *      -I <generated dir> ds1103_rtlib_double.c rm10_ds1103_main.c rm10_board_ds1103.c rm10_rt.c
 *      rm10_hinf.c rm10_traj.c -lm
 * LINES_PER_UNIT (encoder lines per rad or m) and FULL_SCALE (torque at +-10 V) come from the
 * robot file, independently of the generated tables.
 *
 * The simulated board: the time is an integer count of microseconds; encoder counters hold lines
 * (ds1103_inc_init resets them, as the real one does); DAC writes clip to [-1, 1] into a latch that
 * ds1103_dac_strobe copies to the outputs; RTLIB_TIC_READ returns the turnaround the scenario
 * injects for the period. The generated main() starts the sampling interrupt, then loops in its
 * background service forever: master_cmd_server(), called once per background pass, is where
 * this double runs the scenario -- one sampling period per pass while the interrupt runs -- checks
 * the ControlDesk variables and the board outputs, and exits with "N passed, M failed".
 * Scenarios (environment variable HINFGEN_DS1103_SCENARIO): run, overrun, watchdog; for a program
 * generated with a motion, built with -DMOTION_TIME="{...}" -DMOTION_Q="{{...}, ...}" (the motion
 * file's waypoints, independently of the generated tables), also motion, and with -DBAD_POINT=k
 * -DBAD_JOINT=i (0-based: the waypoint outside the limits) motion_outside.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ds1103_rtlib_decl.h"

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define STR_(a) #a
#define STR(a) STR_(a)
#define FN(name) CAT(HP, CAT(_, name))
#define MAC(name) CAT(HPU, CAT(_, name))
#define HEADER(p, f) STR(CAT(p, f))

#include HEADER(HP, _rt.h)

#define N MAC(NDOF)
#define CHANNELS 8
typedef FN(real) real;

/* ---- the ControlDesk variables of the generated main ---- */
extern volatile real FN(q)[N], FN(qr)[N], FN(tau)[N], FN(u)[N], FN(move_qf)[N];
extern volatile real FN(turnaround), FN(turnaround_max), FN(turnaround_limit), FN(move_T);
extern volatile int FN(move_request), FN(move_status), FN(stop_request), FN(moving);
extern volatile int FN(stopped), FN(stop_reason), FN(watchdog_tripped);
extern volatile unsigned long FN(param_rejected), FN(clipped_count), FN(ticks);

static const double lines_per_unit[N] = LINES_PER_UNIT;
#if defined(MOTION_TIME)
extern volatile int FN(motion_request), FN(motion_status), FN(motion_bad_point), FN(motion_bad_joint);
static const double motion_time[] = MOTION_TIME;
static const double motion_q[][N] = MOTION_Q;
#define MOTION_POINTS ((long)(sizeof motion_time / sizeof motion_time[0]))
#endif
#if defined(MOTION_TIME) || defined(BAD_POINT)
/* <p>_motion_status, as the generated main documents it */
#define STARTED 0
#define REFUSED (-1)
#define OUTSIDE (-2)
#endif
static const double full_scale[N] = FULL_SCALE;

/* ---- the simulated board ---- */
volatile UInt32 dsstd_init_flag = 0;
static int init_calls = 0, dac_mode = -1, inc_mode[CHANNELS + 1], inc_inits = 0;
static double counter[CHANNELS + 1];    /* encoder lines */
static double latch[CHANNELS + 1], out[CHANNELS + 1];
static int writes_since_strobe = 0, strobes = 0, strobe_writes_ok = 1;
static int interrupts_on = 1, stop_writes_masked = 1, zero_writes = 0;
static unsigned long now_us = 0, tic_us = 0;
static double cost = 0.0;               /* turnaround injected for the period being run */
static void (*isr)(void) = NULL;
static double isr_period = 0.0;
static int isr_running = 0, isr_begin = 0, isr_end = 0, isr_service = 0, isr_nested = 0;

void rtlib_background_hook_process(void) {}
void ds1103_init(void)
{
    int ch;
    ++init_calls;
    for (ch = 0; ch <= CHANNELS; ++ch) {
        counter[ch] = 1000.0 + ch; /* whatever the counters hold before ds1103_inc_init */
        inc_mode[ch] = -1;
    }
}
UInt32 ds1103_get_interrupt_status(void) { return (UInt32)interrupts_on; }
void ds1103_set_interrupt_status(UInt32 status) { interrupts_on = (int)status; }
void ds1103_global_interrupt_disable(void) { interrupts_on = 0; }
void ds1103_start_isr_timerA(Float64 period, void (*handler)(void))
{
    isr_period = period;
    isr = handler;
    isr_running = 1;
}
void ds1103_begin_isr_timerA(void) { isr_nested += isr_begin != isr_end; ++isr_begin; }
void ds1103_end_isr_timerA(void) { ++isr_end; }
void ds1103_tic_start(void) { tic_us = now_us; }
Float64 ds1103_tic_read(void) { return (double)(now_us - tic_us) * 1e-6 + cost; }
rtlib_tic_t ds1103_tic_count(void) { return (rtlib_tic_t)now_us; }
Float64 ds1103_tic_elapsed(rtlib_tic_t count) { return (double)(now_us - (unsigned long)count) * 1e-6; }
void ds1103_cpu_temperature(void) {}
void host_service(Int32 nr, Int32 ts)
{
    (void)ts;
    isr_service += nr == 1;
}
void elog_service(void) {}

void ds1103_dac_init(UInt16 mode) { dac_mode = (int)mode; }
void ds1103_dac_write(UInt16 channel, Float64 value)
{
    if (channel >= 1 && channel <= CHANNELS) {
        latch[channel] = value > 1.0 ? 1.0 : (value < -1.0 ? -1.0 : value);
    }
    if (value == 0.0) {
        ++zero_writes;
        stop_writes_masked = stop_writes_masked && (!isr_running ? !interrupts_on : 1);
    }
    ++writes_since_strobe;
}
void ds1103_dac_strobe(void)
{
    int ch;
    for (ch = 1; ch <= CHANNELS; ++ch) {
        out[ch] = latch[ch];
    }
    strobe_writes_ok = strobe_writes_ok && writes_since_strobe == N;
    writes_since_strobe = 0;
    ++strobes;
}
void ds1103_inc_init(UInt16 channel, UInt16 mode)
{
    if (channel >= 1 && channel <= CHANNELS) {
        inc_mode[channel] = (int)mode;
        counter[channel] = 0.0;
        ++inc_inits;
    }
}
Float64 ds1103_inc_position_read(UInt16 channel, UInt16 line_subdiv)
{
    (void)line_subdiv;
    return channel >= 1 && channel <= CHANNELS ? counter[channel] : 0.0;
}

/* ---- checks ---- */
static int passed = 0, failed = 0;

static void check(int ok, const char *what, long period)
{
    if (ok) {
        ++passed;
    } else {
        ++failed;
        printf("FAIL (period %ld): %s\n", period, what);
    }
}

static double clamp1(double x)
{
    return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
}

/* The encoders of an ideal arm that follows the reference, to a quarter line (4x subdivision). */
static void encoders_follow_the_reference(void)
{
    int i;
    for (i = 0; i < N; ++i) {
        counter[i + 1] = floor(4.0 * (double)FN(qr)[i] * lines_per_unit[i] + 0.5) / 4.0;
    }
}

static int outputs_are_zero(void)
{
    int i, ok = 1;
    for (i = 0; i < N; ++i) {
        ok = ok && out[i + 1] == 0.0;
    }
    return ok;
}

/* DAC i = clip(tau_i / full scale_i), latched, one strobe for all joints; the clip is counted. */
static void check_dac_scaling(long k, unsigned long *clipped)
{
    int i, ok = 1, any = 0;
    double want;
    for (i = 0; i < N; ++i) {
        want = (double)FN(tau)[i] / full_scale[i];
        any = any || fabs(want) > 1.0;
        ok = ok && (double)FN(u)[i] == clamp1(want) && out[i + 1] == (double)FN(u)[i];
    }
    *clipped += any;
    check(ok, "DAC = clip(tau / full scale) on every channel", k);
    check(FN(clipped_count) == *clipped, "every clipped period is counted", k);
}

static double injected(long k)
{
    return (double)(50 + k % 13) * 1e-6;
}

/* One sampling period at t = k DT with turnaround c; it strobes the DACs once after writing every
 * channel (twice in an overrun: the torque, then zero). */
static void run_period(long k, double c, int strobes_expected)
{
    int strobes_before = strobes;
    now_us = (unsigned long)k * (unsigned long)(MAC(DT) * 1e6 + 0.5);
    cost = c;
    isr();
    check(strobes == strobes_before + strobes_expected && strobe_writes_ok,
          "the DACs are strobed once after writing every channel", k);
}

static void finish(void)
{
    check(isr_begin == isr_end && isr_nested == 0, "every ISR opens and closes with ISR_BEGIN/ISR_END", -1);
    printf("%d passed, %d failed\n", passed, failed);
    exit(failed == 0 ? 0 : 1);
}

static void check_start(void)
{
    int i, modes = 1;
    check(init_calls == 1 && dsstd_init_flag == 1, "init() runs ds1103_init once", 0);
    check(dac_mode == DS1103_DACMODE_LATCHED, "the DACs are in latched mode", 0);
    for (i = 0; i < N; ++i) {
        modes = modes && inc_mode[i + 1] == (i + 1 <= 5 ? 0x0 : 0x1);
    }
    check(inc_inits == N && modes, "every encoder channel is initialised (32-bit counter on channel 6)", 0);
    check(isr != NULL && isr_period == (double)MAC(DT), "RTLIB_SRT_START(DT, isr)", 0);
    check(outputs_are_zero(), "zero torque before the first period", 0);
}

/* Encoders, DACs, turnaround, ControlDesk parameters, the operator's move and stop. */
static void scenario_run(long k, unsigned long *clipped, double *turn_max)
{
    static long move_end = -1;
    static double limit = 0.0;
    int i, ok;
    long settle = (long)((double)MAC(PAPER_T) / (double)MAC(DT) + 0.5);
    if (k == 50) { /* counts -> radians: +20 lines on even joints, -20 on odd ones */
        for (i = 0; i < N; ++i) {
            counter[i + 1] += i % 2 ? -20.0 : 20.0;
        }
    }
    if (k == 100) {
        limit = (double)FN(turnaround_limit);
        FN(turnaround_limit) = (real)(2.0 * (double)MAC(DT)); /* out of range: put back */
    }
    if (k == 200 || k == 300) {
        FN(move_request) = 1;
    }
    if (move_end > 0 && k == move_end + 10) {
        FN(stop_request) = 1;
    }
    if (move_end > 0 && k == move_end + 20) {
        FN(move_request) = 1;
    }
    run_period(k, injected(k), 1);
    if (k == 50) {
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && fabs((double)FN(q)[i] - counter[i + 1] / lines_per_unit[i]) <= 1e-12 * fabs((double)FN(q)[i])
                 && (i % 2 ? FN(q)[i] < 0 : FN(q)[i] > 0);
        }
        check(ok, "q = (lines - lines at init) / (lines per unit): sign and scale", k);
    } else {
        encoders_follow_the_reference();
    }
    *turn_max = injected(k) > *turn_max ? injected(k) : *turn_max;
    if (!FN(stopped)) {
        check((double)FN(turnaround) == injected(k) && (double)FN(turnaround_max) == *turn_max,
              "turnaround and its maximum are RTLIB_TIC_READ's", k);
        check(FN(ticks) == (unsigned long)k + 1, "one tick per period", k);
        check_dac_scaling(k, clipped);
    }
    if (k == 100) {
        check(FN(param_rejected) == 1 && (double)FN(turnaround_limit) == limit && limit > 0.0,
              "a turnaround limit above DT is put back and counted", k);
    }
    if (k == 200) {
        check(FN(move_request) == 0 && FN(move_status) == 0 && FN(moving), "the operator's move starts", k);
    }
    if (k == 300) {
        check(FN(move_request) == 0 && FN(move_status) == -1 && FN(moving), "a move while moving is refused", k);
    }
    if (k > 200 && move_end < 0 && !FN(moving)) {
        move_end = k;
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && fabs((double)FN(qr)[i] - (double)FN(move_qf)[i]) <= 1e-12;
        }
        check(ok && k >= 200 + settle && k <= 201 + settle, "the move reaches qf after move_T", k);
    }
    if (move_end > 0 && k == move_end + 10) {
        check(FN(stopped) && FN(stop_reason) == MAC(RT_STOP_REQUEST) && outputs_are_zero(),
              "the operator's stop: zero on every DAC", k);
    }
    if (move_end > 0 && k > move_end + 10) {
        check(FN(stopped) && outputs_are_zero(), "a stop is latched", k);
    }
    if (move_end > 0 && k == move_end + 20) {
        check(FN(move_status) == -1 && FN(move_request) == 0, "no move after a stop", k);
        check(*clipped > 0, "the scenario clipped a DAC", k);
        finish();
    }
    if (k > 20000) {
        check(0, "the scenario ended", k);
        finish();
    }
}

/* An overrun at period 500: stop at once with zero torque. */
static void scenario_overrun(long k)
{
    double c = k == 500 ? 0.95 * (double)MAC(DT) : injected(k);
    run_period(k, c, k == 500 ? 2 : 1);
    encoders_follow_the_reference();
    if (k < 500) {
        check(!FN(stopped), "no stop before the overrun", k);
    } else {
        check(FN(stopped) && FN(stop_reason) == MAC(RT_STOP_OVERRUN) && outputs_are_zero(),
              "an overrun stops with zero torque", k);
    }
    if (k == 500) {
        check((double)FN(turnaround) == c && (double)FN(turnaround_max) == c, "the overrun's turnaround", k);
    }
    if (k == 600) {
        finish();
    }
}

/* The interrupt stops after period 299 (as RTLib stops it on an overrun it detects): the
 * background loop must write zero torque after the watchdog timeout, with interrupts masked. */
static void scenario_watchdog(long pass)
{
    static unsigned long last_start = 0;
    static long last_pass = -1;
    unsigned long step = (unsigned long)(MAC(DT) * 1e6 + 0.5) / 10;
    double elapsed;
    if (pass < 300) {
        run_period(pass, injected(pass), 1);
        encoders_follow_the_reference();
        last_start = now_us;
        check(!FN(watchdog_tripped) && !FN(stopped), "no trip while the interrupt runs", pass);
        return;
    }
    if (pass == 300) {
        isr_running = 0;
        zero_writes = 0;
        stop_writes_masked = 1;
        check(!outputs_are_zero(), "torque on the DACs when the interrupt stops", pass);
    }
    /* the watchdog check of the previous pass ran at the previous time */
    elapsed = (double)(now_us - last_start) * 1e-6;
    if (pass > 300) {
        if (elapsed > (double)MAC(RT_WATCHDOG_TIMEOUT) && last_pass < 0) {
            last_pass = pass;
            check(FN(watchdog_tripped) == 1 && FN(stopped) == 1 && FN(stop_reason) == MAC(RT_STOP_WATCHDOG),
                  "the watchdog trips after its timeout", pass);
            check(outputs_are_zero() && zero_writes == N && stop_writes_masked && interrupts_on,
                  "zero torque written with interrupts masked, then restored", pass);
        } else if (last_pass < 0) {
            check(!FN(watchdog_tripped) && !outputs_are_zero(), "no trip before the timeout", pass);
        }
    }
    if (last_pass > 0 && pass == last_pass + 5) {
        check(zero_writes == N, "the watchdog writes zero once", pass);
        finish();
    }
    if (pass > 2000) {
        check(0, "the watchdog tripped", pass);
        finish();
    }
    now_us += step;
}

#if defined(MOTION_TIME)
/* The operator's motion request at period 100, from q = 0: the reference passes through every
 * waypoint after the first at its time, a second request while moving is refused, and the motion
 * ends at its last waypoint. */
static void scenario_motion(long k)
{
    static const long start = 100;
    long j, at;
    int i, ok;
    if (k == start || k == start + 10) {
        FN(motion_request) = 1;
    }
    run_period(k, injected(k), 1);
    encoders_follow_the_reference();
    check(!FN(stopped), "the motion runs without a stop", k);
    if (k < start) {
        check(!FN(moving) && FN(qr)[0] == 0.0, "the arm holds q = 0 until the request", k);
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && (double)FN(move_qf)[i] == motion_q[MOTION_POINTS - 1][i];
        }
        check(ok, "the operator's move goes to the motion's last waypoint by default", k);
    }
    if (k == start) {
        check(FN(motion_request) == 0 && FN(motion_status) == STARTED && FN(moving)
              && FN(motion_bad_point) == -1 && FN(motion_bad_joint) == -1, "the operator's motion starts", k);
    }
    if (k == start + 10) {
        check(FN(motion_request) == 0 && FN(motion_status) == REFUSED && FN(moving),
              "a motion request while moving is refused", k);
    }
    for (j = 1; j < MOTION_POINTS; ++j) {
        at = start + (long)(motion_time[j] / (double)MAC(DT) + 0.5);
        if (k == at) {
            ok = 1;
            for (i = 0; i < N; ++i) {
                ok = ok && fabs((double)FN(qr)[i] - motion_q[j][i]) <= 1e-9;
            }
            check(ok, "the reference is at each waypoint at its time", k);
            check(FN(moving) == (j < MOTION_POINTS - 1), "moving until the last waypoint", k);
        }
    }
    at = start + (long)(motion_time[MOTION_POINTS - 1] / (double)MAC(DT) + 0.5);
    if (k > at && k <= at + 50) {
        ok = 1;
        for (i = 0; i < N; ++i) {
            ok = ok && fabs((double)FN(qr)[i] - motion_q[MOTION_POINTS - 1][i]) <= 1e-9
                 && fabs((double)FN(q)[i] - motion_q[MOTION_POINTS - 1][i]) <= 1e-4;
        }
        check(ok && !FN(moving), "the arm rests at the last waypoint", k);
    }
    if (k == at + 50) {
        finish();
    }
    if (k > 100000) {
        check(0, "the motion ended", k);
        finish();
    }
}
#endif

#if defined(BAD_POINT)
/* A motion with a waypoint outside the position limits: the request is refused, the ControlDesk
 * variables name the waypoint and the joint, and nothing moves. */
static void scenario_motion_outside(long k)
{
    int i, ok;
    if (k == 100) {
        FN(motion_request) = 1;
    }
    run_period(k, injected(k), 1);
    encoders_follow_the_reference();
    ok = !FN(moving) && !FN(stopped);
    for (i = 0; i < N; ++i) {
        ok = ok && FN(qr)[i] == 0.0;
    }
    check(ok, "nothing moves", k);
    if (k == 100) {
        check(FN(motion_request) == 0 && FN(motion_status) == OUTSIDE, "the motion is refused", k);
    }
    if (k >= 100) {
        check(FN(motion_bad_point) == BAD_POINT && FN(motion_bad_joint) == BAD_JOINT,
              "the waypoint and the joint outside the limits", k);
    } else {
        check(FN(motion_bad_point) == -1 && FN(motion_bad_joint) == -1, "no bad waypoint before the request", k);
    }
    if (k == 400) {
        finish();
    }
}
#endif

void master_cmd_server(void)
{
    static long pass = -1;
    static unsigned long clipped = 0;
    static double turn_max = 0.0;
    const char *scenario = getenv("HINFGEN_DS1103_SCENARIO");
    ++pass;
    if (pass == 0) {
        check_start();
    }
    if (scenario == NULL || strcmp(scenario, "run") == 0) {
        scenario_run(pass, &clipped, &turn_max);
    } else if (strcmp(scenario, "overrun") == 0) {
        scenario_overrun(pass);
    } else if (strcmp(scenario, "watchdog") == 0) {
        scenario_watchdog(pass);
#if defined(MOTION_TIME)
    } else if (strcmp(scenario, "motion") == 0) {
        scenario_motion(pass);
#endif
#if defined(BAD_POINT)
    } else if (strcmp(scenario, "motion_outside") == 0) {
        scenario_motion_outside(pass);
#endif
    } else {
        printf("unknown HINFGEN_DS1103_SCENARIO %s\n", scenario);
        exit(2);
    }
    check(isr_service == isr_begin, "host_service(1, 0) once per ISR", pass);
}
