/* A firmware host running the whole method through the COTRATE C ABI (include/cotrate.h):
 * scalar channels, camera images, LiDAR clouds, odometry poses and a goal in; scores, the
 * traversability map, the 2.5-D cost grid and the path out.
 *
 * Usage: host_full PROFILE.toml BACKBONE.onnx INPUTS.dump [threads|single|external]
 * The lane mode (default threads): with `external` the host runs one task (a pthread) per
 * lane that steps it with cotrate_step_lane, as a firmware host with its own scheduler does.
 * INPUTS.dump is the log as a host receives it, in order (C does not read MCAP; the test
 * `c_host_full` writes it from a simulated log). Little-endian, after the magic "CTRDUMP1":
 *   'G' f64 x, f64 y                                   goal (odom)
 *   'S' i64 stamp_ns, u32 n, n x (u32 channel, f64 value)   a scalar message
 *   'P' i64 stamp_ns, f64 position[3], f64 quaternion_xyzw[4]   an odometry pose
 *   'I' i64 stamp_ns, u32 width, height, stride, encoding, u64 len, len bytes   an image
 *   'C' i64 stamp_ns, u64 count, count x f32 x y z   a LiDAR cloud
 *   'E'                                                end of input
 * Bulk records are pushed as they come; a scalar message is pushed channel by channel and
 * the core advanced to its stamp, then every output is polled. Output lines (stdout):
 *   s STAMP_S SCORE                       a score
 *   t STAMP_NS W H HASH                   a new traversability map (FNV-1a of the float bits)
 *   m STAMP_NS W H OX OY RES HASH         a new 2.5-D cost grid (FNV-1a of the cells)
 *   p STAMP_NS N                          a new plan with N points
 *   path N, then N lines "X Y"            the last path, at the end
 *   digest HEX                            the run's output digest
 * Exit 0 on success, 1 on any error (with the core's message on stderr). A cloud dropped on
 * a full queue is counted by the core (as `cotrate run` does) and here, not an error. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cotrate.h"

static FILE *in;
static CotrateCore *core;

/* The host's lane tasks (external lane mode). */
static atomic_int stop_tasks;
static pthread_t tasks[2];
static int n_tasks;

static void stop_lane_tasks(void) {
    atomic_store(&stop_tasks, 1);
    for (int i = 0; i < n_tasks; i++) pthread_join(tasks[i], NULL);
    n_tasks = 0;
}

static int fail(const char *what, int32_t code) {
    fprintf(stderr, "%s failed (%d): %s\n", what, (int)code,
            core != NULL ? cotrate_last_error(core) : "");
    stop_lane_tasks(); /* before the core they step goes */
    cotrate_close(core);
    return 1;
}

/* Read exactly n bytes (the dump is little-endian, as the hosts this runs on). */
static int get(void *p, size_t n) { return fread(p, 1, n, in) == n; }

static uint64_t fnv1a(const void *p, size_t n, uint64_t h) {
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        h = (h ^ b[i]) * 1099511628211ULL;
    }
    return h;
}
#define FNV_START 14695981039346656037ULL

/* Output buffers, sized on the first poll that asks for more (the host's own memory). */
static float *trav;
static size_t trav_cap;
static int8_t *cells;
static size_t cells_cap;
static double *path;
static size_t path_cap;
static size_t path_n;

static int grow(void **p, size_t *cap, size_t need, size_t elem) {
    free(*p);
    *p = malloc(need * elem);
    *cap = *p != NULL ? need : 0;
    return *p != NULL;
}

static int poll_all(void) {
    double stamp;
    float score;
    while (cotrate_poll_score(core, &stamp, &score) == 1) {
        printf("s %.17g %.9g\n", stamp, (double)score);
    }
    int64_t ns;
    uint32_t w, h;
    int32_t rc = cotrate_poll_traversability(core, &ns, trav, trav_cap, &w, &h);
    if (rc == COTRATE_E_BUFFER_TOO_SMALL && grow((void **)&trav, &trav_cap, (size_t)w * h, sizeof *trav)) {
        rc = cotrate_poll_traversability(core, &ns, trav, trav_cap, &w, &h);
    }
    if (rc < 0) {
        return fail("cotrate_poll_traversability", rc);
    }
    if (rc == 1) {
        printf("t %lld %u %u %016llx\n", (long long)ns, w, h,
               (unsigned long long)fnv1a(trav, (size_t)w * h * sizeof *trav, FNV_START));
    }
    CotrateGrid g;
    rc = cotrate_poll_costmap(core, &g, cells, cells_cap);
    if (rc == COTRATE_E_BUFFER_TOO_SMALL && grow((void **)&cells, &cells_cap, (size_t)g.width * g.height, 1)) {
        rc = cotrate_poll_costmap(core, &g, cells, cells_cap);
    }
    if (rc < 0) {
        return fail("cotrate_poll_costmap", rc);
    }
    if (rc == 1) {
        printf("m %lld %u %u %.17g %.17g %.17g %016llx\n", (long long)g.stamp_ns, g.width,
               g.height, g.origin_x, g.origin_y, g.resolution,
               (unsigned long long)fnv1a(cells, (size_t)g.width * g.height, FNV_START));
    }
    rc = cotrate_poll_path(core, &ns, path, path_cap, &path_n);
    if (rc == COTRATE_E_BUFFER_TOO_SMALL && grow((void **)&path, &path_cap, path_n, 2 * sizeof *path)) {
        rc = cotrate_poll_path(core, &ns, path, path_cap, &path_n);
    }
    if (rc < 0) {
        return fail("cotrate_poll_path", rc);
    }
    if (rc == 1) {
        printf("p %lld %zu\n", (long long)ns, path_n);
    }
    return 0;
}

/* One record after its tag: pushed into the core. */
static int feed(int tag, unsigned char **buf, size_t *buf_cap, long *clouds_dropped) {
    int64_t ns;
    int32_t rc = COTRATE_OK;
    if (tag == 'G') {
        double xy[2];
        if (!get(xy, sizeof xy)) return fail("reading a goal", -1);
        rc = cotrate_set_goal(core, xy[0], xy[1]);
        return rc == COTRATE_OK ? 0 : fail("cotrate_set_goal", rc);
    }
    if (!get(&ns, sizeof ns)) return fail("reading a stamp", -1);
    if (tag == 'S') {
        uint32_t n;
        if (!get(&n, sizeof n)) return fail("reading a scalar message", -1);
        for (uint32_t i = 0; i < n; i++) {
            uint32_t ch;
            double v;
            if (!get(&ch, sizeof ch) || !get(&v, sizeof v)) return fail("reading a sample", -1);
            rc = cotrate_push_ns(core, ch, ns, v);
            if (rc != COTRATE_OK) return fail("cotrate_push_ns", rc);
        }
        rc = cotrate_advance_ns(core, ns);
        if (rc != COTRATE_OK) return fail("cotrate_advance_ns", rc);
        return poll_all();
    }
    if (tag == 'P') {
        double p[3], q[4];
        if (!get(p, sizeof p) || !get(q, sizeof q)) return fail("reading a pose", -1);
        rc = cotrate_push_pose(core, ns, p, q);
        return rc == COTRATE_OK ? 0 : fail("cotrate_push_pose", rc);
    }
    uint64_t len;
    uint32_t geom[4];
    if (tag == 'I' && !get(geom, sizeof geom)) return fail("reading an image", -1);
    if (!get(&len, sizeof len)) return fail("reading a length", -1);
    size_t bytes = tag == 'C' ? (size_t)len * 3 * sizeof(float) : (size_t)len;
    if (bytes > *buf_cap) {
        free(*buf);
        *buf = malloc(bytes);
        *buf_cap = *buf != NULL ? bytes : 0;
        if (*buf == NULL) return fail("malloc", -1);
    }
    if (!get(*buf, bytes)) return fail("reading a payload", -1);
    if (tag == 'I') {
        rc = cotrate_push_image(core, ns, geom[0], geom[1], geom[2], geom[3], *buf, bytes);
        return rc == COTRATE_OK ? 0 : fail("cotrate_push_image", rc);
    }
    if (tag == 'C') {
        /* malloc'd memory is aligned for floats. */
        rc = cotrate_push_cloud(core, ns, (const float *)(void *)*buf, (size_t)len);
        if (rc == COTRATE_E_QUEUE_FULL) {
            ++*clouds_dropped;
            return 0;
        }
        return rc == COTRATE_OK ? 0 : fail("cotrate_push_cloud", rc);
    }
    return fail("unknown record", tag);
}

/* The host's task for one lane: step it whenever work is queued, until told to stop. */

static void *lane_task(void *arg) {
    uint32_t lane = *(const uint32_t *)arg;
    const struct timespec idle = {0, 200000};
    while (!atomic_load(&stop_tasks)) {
        int64_t n = cotrate_step_lane(core, lane, INT64_MAX);
        if (n < 0 && n != COTRATE_E_LANE) {
            fprintf(stderr, "cotrate_step_lane(%u): %lld\n", lane, (long long)n);
        }
        if (n <= 0) nanosleep(&idle, NULL);
    }
    return NULL;
}

int main(int argc, char **argv) {
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: %s PROFILE.toml BACKBONE.onnx INPUTS.dump [threads|single|external]\n",
                argv[0]);
        return 1;
    }
    const char *mode = argc == 5 ? argv[4] : "threads";
    uint32_t lanes = strcmp(mode, "single") == 0     ? COTRATE_LANES_SINGLE
                     : strcmp(mode, "external") == 0 ? COTRATE_LANES_EXTERNAL
                                                     : COTRATE_LANES_THREADS;
    CotrateOptions opts;
    memset(&opts, 0, sizeof opts);
    opts.struct_size = sizeof opts;
    opts.profile = argv[1];
    opts.backbone_model = argv[2];
    opts.deterministic = 1;
    opts.lanes = lanes;
    char err[256];
    core = cotrate_open_with(&opts, err, sizeof err);
    if (core == NULL) {
        fprintf(stderr, "cotrate_open_with: %s\n", err);
        return 1;
    }
    static const uint32_t task_lanes[2] = {COTRATE_LANE_PERCEPTION, COTRATE_LANE_MAP};
    if (lanes == COTRATE_LANES_EXTERNAL) {
        for (; n_tasks < 2; n_tasks++) {
            if (pthread_create(&tasks[n_tasks], NULL, lane_task, (void *)&task_lanes[n_tasks]) != 0) {
                return fail("pthread_create", -1);
            }
        }
    }
    in = fopen(argv[3], "rb");
    char magic[8];
    if (in == NULL || !get(magic, sizeof magic) || memcmp(magic, "CTRDUMP1", 8) != 0) {
        return fail("opening the dump", -1);
    }
    unsigned char *buf = NULL;
    size_t buf_cap = 0;
    long clouds_dropped = 0;
    int tag;
    while ((tag = fgetc(in)) != EOF && tag != 'E') {
        if (feed(tag, &buf, &buf_cap, &clouds_dropped) != 0) {
            return 1;
        }
    }
    fclose(in);
    free(buf);
    int32_t rc = cotrate_finish(core);
    stop_lane_tasks();
    if (rc != COTRATE_OK) return fail("cotrate_finish", rc);
    if (poll_all() != 0) return 1;
    printf("path %zu\n", path_n);
    for (size_t i = 0; i < path_n; i++) {
        printf("%.17g %.17g\n", path[2 * i], path[2 * i + 1]);
    }
    char digest[COTRATE_DIGEST_LEN];
    rc = cotrate_digest(core, digest, sizeof digest);
    if (rc != COTRATE_OK) return fail("cotrate_digest", rc);
    printf("digest %s\n", digest);
    fprintf(stderr, "%ld clouds dropped on a full queue\n", clouds_dropped);
    static const char *const names[COTRATE_TIMING_GROUPS] = {"proprio", "learning", "vision",
                                                             "lidar", "planning", "cycle"};
    for (uint32_t g = 0; g < COTRATE_TIMING_GROUPS; g++) {
        CotrateTiming t;
        if (cotrate_timing(core, g, &t) == 1) {
            fprintf(stderr, "timing %s: %llu runs, p50 %.1f us, p99 %.1f us, max %.1f us\n",
                    names[g], (unsigned long long)t.cycles, t.p50_us, t.p99_us, t.max_us);
        }
    }
    cotrate_close(core);
    free(trav);
    free(cells);
    free(path);
    return 0;
}
