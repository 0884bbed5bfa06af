/* The largest gaps a busy thread sees on this machine (BENCHMARKS.md, "Timing": where the
 * 50 ms proprio maxima of an as-fast-as-possible replay come from).
 *
 * Spins on CLOCK_MONOTONIC for SECONDS, pinned to CPU 0, under SCHED_FIFO PRIO (0: the
 * normal scheduler), and prints the largest gap between two reads and how many exceeded
 * 1 / 5 / 20 / 40 ms. Under SCHED_FIFO a thread that never sleeps meets Linux RT throttling
 * (/proc/sys/kernel/sched_rt_runtime_us of sched_rt_period_us): stopped for the rest of
 * each period once it used its runtime.
 *
 *   gcc -O2 -o rt_stall bench/rt_stall.c && ./rt_stall 20 50
 */
#define _GNU_SOURCE
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s SECONDS FIFO_PRIO(0 = normal)\n", argv[0]);
    return 2;
  }
  double dur = atof(argv[1]);
  int fifo = atoi(argv[2]);
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(0, &set);
  if (sched_setaffinity(0, sizeof set, &set)) perror("sched_setaffinity");
  if (fifo) {
    struct sched_param p = {.sched_priority = fifo};
    if (sched_setscheduler(0, SCHED_FIFO, &p)) perror("SCHED_FIFO");
  }
  double t0 = now(), last = t0, max_gap = 0;
  long over[4] = {0, 0, 0, 0};
  const double limit[4] = {1e-3, 5e-3, 20e-3, 40e-3};
  for (;;) {
    double t = now(), gap = t - last;
    last = t;
    if (gap > max_gap) max_gap = gap;
    for (int i = 0; i < 4; i++) over[i] += gap > limit[i];
    if (t - t0 > dur) break;
  }
  printf("%.0f s, fifo %d: max gap %.2f ms; gaps > 1 ms %ld, > 5 ms %ld, > 20 ms %ld, > 40 ms %ld\n",
         dur, fifo, max_gap * 1e3, over[0], over[1], over[2], over[3]);
  return 0;
}
