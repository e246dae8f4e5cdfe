/* A 1 kHz control loop on the tendon-ik C API.
 *
 *   predict MODEL.json TARGETS.csv EXPECTED.csv [ITERATIONS]
 *
 * Loads a model file written by `tendon-ik train`, reads the query rows of
 * TARGETS.csv (its first n_inputs columns, after a header line: the
 * model's inputs in order, e.g. `cut -d, -f2-4` of a file from `collect`) and the
 * CLI's predictions for them from EXPECTED.csv (`tendon-ik predict --out`:
 * its first n_outputs columns), then runs ITERATIONS control ticks of 1 ms
 * (default 500): each tick predicts the next row, checks it against the CLI's
 * numbers bit for bit, and sleeps to the next millisecond. Exits 1 on any
 * mismatch or error, printing why.
 *
 * Build against the static or the shared library, e.g.
 *   cc -O2 -Iinclude examples/c/predict.c target/debug/libtendon_ik_c.a -lpthread -ldl -lm -o predict
 *   cc -O2 -Iinclude examples/c/predict.c -Ltarget/debug -ltendon_ik_c -Wl,-rpath,$PWD/target/debug -o predict
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tendon_ik.h"

#define MAX_ROWS 100000
#define MAX_COLS 16

/* Reads up to `max_rows` rows of the first `n_cols` numbers of a CSV with a
 * header line; returns the number of rows, or -1. */
static long read_csv(const char *path, size_t n_cols, double *out, long max_rows) {
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "cannot open %s\n", path);
        return -1;
    }
    char line[4096];
    if (!fgets(line, sizeof line, f)) {
        fclose(f);
        return 0;
    }
    long n = 0;
    while (n < max_rows && fgets(line, sizeof line, f)) {
        char *p = line;
        for (size_t j = 0; j < n_cols; j++) {
            char *end;
            out[n * n_cols + j] = strtod(p, &end);
            if (end == p) {
                fprintf(stderr, "%s: row %ld, column %zu is not a number\n", path, n + 2, j + 1);
                fclose(f);
                return -1;
            }
            p = (*end == ',') ? end + 1 : end;
        }
        n++;
    }
    fclose(f);
    return n;
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s MODEL.json TARGETS.csv EXPECTED.csv [ITERATIONS]\n", argv[0]);
        return 2;
    }
    long iterations = argc > 4 ? atol(argv[4]) : 500;
    printf("tendon-ik %s (C ABI %d)\n", tik_version(), TIK_ABI_VERSION);

    TikModel *model = NULL;
    TikError *err = NULL;
    if (tik_model_load(argv[1], &model, &err) != TIK_STATUS_OK) {
        fprintf(stderr, "error: %s\n", tik_error_message(err));
        tik_error_free(err);
        return 1;
    }
    size_t n_in = tik_model_n_inputs(model), n_out = tik_model_n_outputs(model);
    /* What a query holds, in order (a history-aware model's history inputs
     * follow its tip: the loop keeps its last `lag` commands and targets). */
    printf("model:");
    for (size_t j = 0; j < n_in; j++) printf("%s%s", j ? "," : " ", tik_model_input_name(model, j));
    printf(" ->");
    for (size_t j = 0; j < n_out; j++) printf("%s%s", j ? "," : " ", tik_model_output_name(model, j));
    printf(" (history lag %zu)\n", tik_model_history_lag(model));
    if (n_in > MAX_COLS || n_out > MAX_COLS || tik_model_input_name(model, n_in) != NULL) {
        fprintf(stderr, "error: the model's widths do not match its names\n");
        return 1;
    }
    double *targets = malloc(sizeof(double) * MAX_ROWS * MAX_COLS);
    double *expected = malloc(sizeof(double) * MAX_ROWS * MAX_COLS);
    long rows = read_csv(argv[2], n_in, targets, MAX_ROWS);
    long rows_expected = read_csv(argv[3], n_out, expected, MAX_ROWS);
    if (rows <= 0 || rows != rows_expected) {
        fprintf(stderr, "error: %ld target rows, %ld expected rows\n", rows, rows_expected);
        return 1;
    }

    /* The loop: everything it touches is allocated above. */
    struct timespec tick;
    clock_gettime(CLOCK_MONOTONIC, &tick);
    double worst_s = 0.0;
    long missed = 0, mismatches = 0;
    for (long i = 0; i < iterations; i++) {
        const double *q = targets + (i % rows) * n_in;
        const double *want = expected + (i % rows) * n_out;
        double out[MAX_COLS];
        double t0 = now_s();
        TikStatus s = tik_model_predict(model, q, n_in, out, n_out);
        double dt = now_s() - t0;
        if (dt > worst_s) worst_s = dt;
        if (s != TIK_STATUS_OK) {
            fprintf(stderr, "error: tick %ld: status %d\n", i, (int)s);
            return 1;
        }
        if (memcmp(out, want, n_out * sizeof(double)) != 0) {
            if (mismatches++ < 5)
                fprintf(stderr, "mismatch at row %ld: %.17g vs the CLI's %.17g\n", i % rows + 2, out[0], want[0]);
        }
        /* Sleep to the next millisecond tick, absolute, so jitter does not accumulate. */
        tick.tv_nsec += 1000000;
        if (tick.tv_nsec >= 1000000000) {
            tick.tv_nsec -= 1000000000;
            tick.tv_sec += 1;
        }
        struct timespec now;
        clock_gettime(CLOCK_MONOTONIC, &now);
        if (now.tv_sec > tick.tv_sec || (now.tv_sec == tick.tv_sec && now.tv_nsec > tick.tv_nsec)) missed++;
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &tick, NULL);
    }

    /* Errors instead of undefined behaviour. */
    double out[MAX_COLS];
    if (tik_model_predict(model, targets, n_in + 1, out, n_out) != TIK_STATUS_SIZE ||
        tik_model_predict(NULL, targets, n_in, out, n_out) != TIK_STATUS_NULL_POINTER) {
        fprintf(stderr, "error: a wrong size or a null handle was not refused\n");
        return 1;
    }
    double novelty;
    TikNoveltyKind kind;
    if (tik_model_novelty(model, targets, n_in, &novelty, &kind) != TIK_STATUS_OK) {
        fprintf(stderr, "error: novelty failed\n");
        return 1;
    }

    printf("c: %ld ticks at 1 kHz over %ld rows: %ld mismatches against the CLI, worst predict %.1f us, %ld missed ticks, novelty of row 2 %.4g (kind %d)\n",
           iterations, rows, mismatches, worst_s * 1e6, missed, novelty, (int)kind);
    tik_model_free(model);
    free(targets);
    free(expected);
    return mismatches == 0 ? 0 : 1;
}
