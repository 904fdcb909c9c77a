/* hb_io.c -- input file, clock and statistics of the benchmark harness (see hb.h). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hb.h"

static int expect(FILE *f, const char *word)
{
    char token[64];
    if (fscanf(f, "%63s", token) != 1 || strcmp(token, word) != 0) {
        fprintf(stderr, "hb_read: expected '%s'\n", word);
        return 0;
    }
    return 1;
}

static int numbers(FILE *f, double *out, long count)
{
    long i;
    for (i = 0; i < count; ++i) {
        if (fscanf(f, "%lf", &out[i]) != 1) {
            fprintf(stderr, "hb_read: expected %ld numbers, read %ld\n", count, i);
            return 0;
        }
    }
    return 1;
}

static int integer(FILE *f, const char *word, int *out)
{
    return expect(f, word) && fscanf(f, "%d", out) == 1;
}

int hb_read(const char *path, hb_input *in)
{
    FILE *f = fopen(path, "r");
    int version = 0, i, n, ok = 1;
    long gain;
    if (!f) {
        fprintf(stderr, "hb_read: cannot open %s\n", path);
        return 1;
    }
    memset(in, 0, sizeof *in);
    ok = integer(f, "hinfbench", &version) && version == 1 && integer(f, "ndof", &in->ndof);
    n = in->ndof;
    if (ok && (n < 1 || n > HB_MAX_DOF)) {
        fprintf(stderr, "hb_read: ndof %d out of range 1..%d\n", n, HB_MAX_DOF);
        ok = 0;
    }
    ok = ok && expect(f, "gravity") && numbers(f, in->gravity, 3);
    for (i = 0; ok && i < n; ++i) {
        hb_joint *j = &in->joint[i];
        ok = integer(f, "joint", &j->kind) && numbers(f, j->rotation, 9) && numbers(f, j->position, 3) &&
             numbers(f, j->axis, 3) && numbers(f, &j->mass, 1) && numbers(f, j->com, 3) &&
             numbers(f, j->inertia, 9) && numbers(f, &j->armature, 1);
    }
    gain = 3L * n * n;
    ok = ok && integer(f, "scalar", &in->scalar) && numbers(f, &in->a, 1) && numbers(f, &in->b, 1) &&
         numbers(f, &in->r, 1);
    ok = ok && expect(f, "ka") && numbers(f, in->ka, gain) && expect(f, "kv") && numbers(f, in->kv, gain) &&
         expect(f, "ku") && numbers(f, in->ku, gain);
    ok = ok && integer(f, "nstates", &in->nstates) && in->nstates > 0;
    if (ok) {
        in->states = (double *)malloc(sizeof(double) * 6 * (size_t)n * (size_t)in->nstates);
        ok = in->states != NULL && numbers(f, in->states, 6L * n * in->nstates);
    }
    ok = ok && integer(f, "batches", &in->batches) && integer(f, "rounds", &in->rounds) &&
         in->batches > 0 && in->rounds > 0 && integer(f, "warmup", &in->warmup) &&
         integer(f, "ncheck", &in->ncheck) && expect(f, "end");
    fclose(f);
    if (ok && in->ncheck > in->nstates) {
        in->ncheck = in->nstates;
    }
    if (!ok) {
        fprintf(stderr, "hb_read: %s is not a valid benchmark input\n", path);
        return 1;
    }
    return 0;
}

double hb_now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int compare(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Percentile by linear interpolation between order statistics (numpy's default). */
static double percentile(const double *sorted, int count, double p)
{
    double position = p * (count - 1);
    int low = (int)position;
    double frac = position - low;
    if (low + 1 >= count) {
        return sorted[count - 1];
    }
    return sorted[low] + frac * (sorted[low + 1] - sorted[low]);
}

void hb_stats_of(double *samples, int count, hb_stats *out)
{
    int i;
    double sum = 0.0;
    qsort(samples, (size_t)count, sizeof(double), compare);
    for (i = 0; i < count; ++i) {
        sum += samples[i];
    }
    out->samples = count;
    out->min = samples[0];
    out->mean = sum / count;
    out->median = percentile(samples, count, 0.5);
    out->p10 = percentile(samples, count, 0.1);
    out->p90 = percentile(samples, count, 0.9);
}

void hb_print(const char *name, double *samples, int count)
{
    hb_stats s;
    hb_stats_of(samples, count, &s);
    printf("time %s %.6g %.6g %.6g %.6g %.6g %d\n", name, s.median, s.p10, s.p90, s.mean, s.min, s.samples);
    fflush(stdout);
}

void hb_print_vector(void *file, const char *tag, int k, const double *v, int count)
{
    int i;
    FILE *f = (FILE *)file;
    fprintf(f, "%s %d", tag, k);
    for (i = 0; i < count; ++i) {
        fprintf(f, " %.17g", v[i]);
    }
    fprintf(f, "\n");
}

int hb_run_cases(const hb_input *in, hb_case *cases, int count)
{
    hb_input round = *in;
    int r, c, done = 0, status = 0;
    for (c = 0; c < count; ++c) {
        cases[c].samples = (double *)malloc(sizeof(double) * (size_t)in->batches);
        if (!cases[c].samples) {
            return -1;
        }
    }
    for (r = 0; r < in->rounds && done < in->batches; ++r) {
        int chunk = (in->batches - done) / (in->rounds - r);
        if (chunk < 1) {
            chunk = 1;
        }
        round.batches = chunk;
        round.warmup = r == 0 ? in->warmup : 0;
        for (c = 0; c < count; ++c) {
            int result = cases[c].run(&round, cases[c].samples + done);
            if (result != 0 && status == 0) {
                fprintf(stderr, "%s returned %d\n", cases[c].name, result);
                status = result;
            }
        }
        done += chunk;
    }
    for (c = 0; c < count; ++c) {
        hb_print(cases[c].name, cases[c].samples, done);
        free(cases[c].samples);
        cases[c].samples = NULL;
    }
    return status;
}
