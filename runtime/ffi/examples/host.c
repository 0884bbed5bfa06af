/* A minimal firmware host for the COTRATE C ABI (include/cotrate.h).
 *
 * Usage: host PROFILE.toml SAMPLES.txt
 * SAMPLES.txt holds one input message per line, in log order:
 *   STAMP_S N CH_1 VALUE_1 ... CH_N VALUE_N
 * (as a control loop would receive them: a sensor message with its header stamp and the
 * profile channels it carries). For each message the host pushes every sample, then advances
 * the core to the stamp; it prints every new score as "STAMP_S SCORE" and, at the end, the
 * number of scores. Exit 0 on success, 1 on any error (with the core's message on stderr). */
#include <stdio.h>
#include <stdlib.h>

#include "cotrate.h"

static int fail(CotrateCore *core, const char *what, int32_t code) {
    fprintf(stderr, "%s failed (%d): %s\n", what, (int)code, cotrate_last_error(core));
    cotrate_close(core);
    return 1;
}

static void drain(CotrateCore *core, long *count) {
    double stamp;
    float score;
    while (cotrate_poll_score(core, &stamp, &score) == 1) {
        printf("%.17g %.9g\n", stamp, (double)score);
        ++*count;
    }
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s PROFILE.toml SAMPLES.txt\n", argv[0]);
        return 1;
    }
    char err[256];
    CotrateCore *core = cotrate_open(argv[1], NULL, 1, err, sizeof err);
    if (core == NULL) {
        fprintf(stderr, "cotrate_open: %s\n", err);
        return 1;
    }
    FILE *in = fopen(argv[2], "r");
    if (in == NULL) {
        perror(argv[2]);
        cotrate_close(core);
        return 1;
    }
    const int32_t channels = cotrate_channel_count(core);
    long scores = 0;
    double stamp;
    int n;
    while (fscanf(in, "%lf %d", &stamp, &n) == 2) {
        for (int i = 0; i < n; ++i) {
            unsigned ch;
            double value;
            if (fscanf(in, "%u %lf", &ch, &value) != 2) {
                fclose(in);
                return fail(core, "reading samples", -1);
            }
            int32_t rc = cotrate_push(core, ch, stamp, value);
            if (rc != COTRATE_OK) {
                fclose(in);
                return fail(core, "cotrate_push", rc);
            }
        }
        int32_t rc = cotrate_advance(core, stamp);
        if (rc != COTRATE_OK) {
            fclose(in);
            return fail(core, "cotrate_advance", rc);
        }
        drain(core, &scores);
    }
    fclose(in);
    int32_t rc = cotrate_finish(core);
    if (rc != COTRATE_OK) {
        return fail(core, "cotrate_finish", rc);
    }
    drain(core, &scores);
    fprintf(stderr, "%ld scores from %d channels\n", scores, (int)channels);
    /* Execution time per rate group (groups that never ran report 0). */
    static const char *const names[COTRATE_TIMING_GROUPS] = {"proprio", "learning", "vision",
                                                             "lidar", "planning", "cycle"};
    for (uint32_t g = 0; g < COTRATE_TIMING_GROUPS; g++) {
        CotrateTiming t;
        if (cotrate_timing(core, g, &t) == 1) {
            fprintf(stderr, "timing %s: %llu runs, p50 %.1f us, p99 %.1f us, max %.1f us, budget %.0f us, %llu overruns\n",
                    names[g], (unsigned long long)t.cycles, t.p50_us, t.p99_us, t.max_us,
                    t.budget_us, (unsigned long long)t.overruns);
        }
    }
    /* Peak resident memory (Linux), for the README's memory figure. */
    FILE *status = fopen("/proc/self/status", "r");
    char line[128];
    while (status != NULL && fgets(line, sizeof line, status) != NULL) {
        if (line[0] == 'V' && line[1] == 'm' && line[2] == 'H' && line[3] == 'W') {
            fputs(line, stderr);
        }
    }
    if (status != NULL) {
        fclose(status);
    }
    cotrate_close(core);
    return 0;
}
