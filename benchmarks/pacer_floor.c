/* The machine's own real-time floor: the same pacing as rtcosim's tick loop (absolute
 * releases on CLOCK_MONOTONIC, sleep until spin_ns before each release, then spin)
 * with no work at all, laid out like the run it stands beside: one thread per worker,
 * each pinned to that worker's CPU and, with a priority, under SCHED_FIFO with its memory
 * locked (what `--cpus` and `--rt-priority` give the workers). A tick is done when every
 * thread has reached its release (a multi-worker tick needs all its workers), so its
 * turnaround is the latest thread's. Prints the turnaround distribution (completion -
 * release, us) and the missed deadlines, so benchmarks/realtime.py can put rtcosim's
 * figures next to what an empty loop achieves on the same cores at the same time.
 *
 * The spin margin adapts to the wake-ups measured exactly as the tick loop's does (the
 * same header, orchestrator/engine/spin_adapt.h), from SPIN_NS; SPIN_NS >= PERIOD_NS
 * never sleeps (--busy-wait).
 *
 * Output, one line: median p99 p99.9 max (turnaround, us) misses margin (us, at the end)
 * episodes (runs of consecutive misses: one stall misses several ticks in a row) and the
 * first release (CLOCK_MONOTONIC ns).
 *
 * Usage: pacer_floor PERIOD_NS TICKS SPIN_NS [CPUS [PRIORITY [FIRST_RELEASE_NS]]]
 *   CPUS: comma-separated CPU numbers, one thread each ("-" or absent: one thread, unpinned)
 *   PRIORITY: SCHED_FIFO priority 1..99 (0 or absent: normal scheduling)
 *   FIRST_RELEASE_NS: the first release on CLOCK_MONOTONIC (0 or absent: 20 ms from now);
 *     beside a run, half a period away from the run's own releases, so the two loops
 *     never compete for the CPU at a release (at the same FIFO priority the first to
 *     wake would hold it through the other's release)
 * Exit 3 (with a line on stderr) when the CPU or the priority cannot be had. */
#define _GNU_SOURCE
#include <pthread.h>
#include <stdbool.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>

#include "spin_adapt.h" /* built with -I orchestrator/engine */

#define MAX_THREADS 64

static int64_t now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

typedef struct {
    int cpu, priority, failed;
    int64_t period, ticks, spin, t0;
    int64_t *ta; /* turnaround of each tick, ns */
    spin_adapt_t adapt;
    pthread_barrier_t *ready;
} pacer_t;

static void *pace(void *arg) {
    pacer_t *p = arg;
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    if (p->cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(p->cpu, &set);
        if (sched_setaffinity(0, sizeof set, &set) != 0) { fprintf(stderr, "pacer_floor: cannot pin to CPU %d\n", p->cpu); p->failed = 1; }
    }
    if (p->priority > 0) {
        struct sched_param sp = {.sched_priority = p->priority};
        if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
            fprintf(stderr, "pacer_floor: SCHED_FIFO %d not permitted\n", p->priority);
            p->failed = 1;
        }
    }
    for (int64_t n = 0; n < p->ticks; n++) p->ta[n] = 0; /* pre-faulted */
    pthread_barrier_wait(p->ready);
    if (p->failed) return NULL;
    bool busy = p->spin >= p->period;
    spin_adapt_reset(&p->adapt, p->period, p->spin);
    for (int64_t n = 0; n < p->ticks; n++) {
        int64_t release = p->t0 + n * p->period;
        if (!busy) spin_sleep_before(&p->adapt, release, 0);
        while (now() < release) {}
        p->ta[n] = now() - release;
    }
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 4) return 2;
    int64_t period = atoll(argv[1]), ticks = atoll(argv[2]), spin = atoll(argv[3]);
    int priority = argc > 5 ? atoi(argv[5]) : 0;
    int cpus[MAX_THREADS], n = 0;
    if (argc > 4 && strcmp(argv[4], "-") != 0) {
        for (char *tok = strtok(argv[4], ","); tok && n < MAX_THREADS; tok = strtok(NULL, ",")) cpus[n++] = atoi(tok);
    } else {
        cpus[n++] = -1;
    }
    if (ticks < 1 || n < 1) return 2;
    if (priority > 0 && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr, "pacer_floor: mlockall not permitted\n");
        return 3;
    }
    pacer_t p[MAX_THREADS];
    pthread_t th[MAX_THREADS];
    pthread_barrier_t ready;
    pthread_barrier_init(&ready, NULL, (unsigned)n + 1);
    int64_t first = argc > 6 ? atoll(argv[6]) : 0;
    int64_t t0 = now() + 20000000; /* every thread pinned and prioritised by then */
    if (first > 0) { /* the given phase, from the first of its releases after t0 */
        while (first < t0) first += period;
        t0 = first;
    }
    for (int i = 0; i < n; i++) {
        p[i] = (pacer_t){.cpu = cpus[i], .priority = priority, .period = period, .ticks = ticks, .spin = spin,
                         .t0 = t0, .ready = &ready};
        p[i].ta = malloc((size_t)ticks * sizeof(int64_t));
        if (!p[i].ta || pthread_create(&th[i], NULL, pace, &p[i]) != 0) return 2;
    }
    pthread_barrier_wait(&ready);
    int failed = 0;
    for (int i = 0; i < n; i++) { pthread_join(th[i], NULL); failed |= p[i].failed; }
    if (failed) return 3;
    long misses = 0, episodes = 0; /* episodes: runs of consecutive misses (one stall misses several) */
    int64_t *ta = p[0].ta; /* the tick's turnaround: its latest thread's */
    for (int64_t k = 0; k < ticks; k++) {
        for (int i = 1; i < n; i++)
            if (p[i].ta[k] > ta[k]) ta[k] = p[i].ta[k];
        if (ta[k] > period) {
            misses++;
            if (k == 0 || ta[k - 1] <= period) episodes++;
        }
    }
    const char *dump = getenv("PACER_FLOOR_MISSES"); /* a file for the ticks that missed (diagnosis) */
    if (dump) {
        FILE *f = fopen(dump, "w");
        if (f) {
            for (int64_t k = 0; k < ticks; k++)
                if (ta[k] > period) fprintf(f, "%lld %lld\n", (long long)k, (long long)ta[k]);
            fclose(f);
        }
    }
    qsort(ta, (size_t)ticks, sizeof *ta, cmp);
    int64_t margin = 0;
    for (int i = 0; i < n; i++)
        if (p[i].adapt.margin > margin) margin = p[i].adapt.margin;
    printf("%.2f %.2f %.2f %.2f %ld %.1f %ld %lld\n", ta[ticks / 2] / 1e3, ta[(int64_t)(ticks * 0.99)] / 1e3,
           ta[(int64_t)(ticks * 0.999)] / 1e3, ta[ticks - 1] / 1e3, misses, margin / 1e3, episodes, (long long)t0);
    return 0;
}
