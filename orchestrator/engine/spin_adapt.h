/* The adaptive spin margin of a paced loop: shared by the tick loop (tickloop.c) and the
 * machine's floor it is measured against (benchmarks/pacer_floor.c), so both pace alike.
 *
 * A paced loop sleeps until `margin` before each release and spins the rest, so that a
 * late wake-up does not delay the tick. How late a wake-up is depends on the sleep's
 * length and changes from run to run on a virtual machine: the host polls a halted vCPU
 * for a while (KVM halt_poll_ns, 200 us by default), so a 200 us sleep wakes ~3 us late
 * but a 990 us one 10-25 us (median) and 40-57 us at the 99th percentile (measured on the
 * project's VMs, benchmarks/RESULTS.md). A margin measured once with short sleeps was too
 * short at 1 kHz. So the loop measures every wake-up it makes and keeps the margin at the
 * 99th percentile of them plus 5 us, within [10 us, a tenth of the period] (the spin's
 * share of one core); the initial margin until 64 wake-ups are seen.
 *
 * Call order: spin_adapt_reset once per period (and when the period changes), then
 * spin_sleep_before before each release; the caller spins from its return to the release.
 * Not thread-safe: one spin_adapt_t per pacing thread. */
#ifndef RTCOSIM_SPIN_ADAPT_H
#define RTCOSIM_SPIN_ADAPT_H

#include <stdint.h>
#include <string.h>
#include <time.h>

#define WAKE_BINS 256              /* lateness histogram: 1 us bins (the last: more) */
#define WAKE_QUANTILE_PERMILLE 990 /* the margin covers this share of the wake-ups ... */
#define WAKE_GUARD_NS 5000         /* ... plus this */
#define WAKE_WINDOW 8192           /* counts halve when they reach this: recent wake-ups weigh most */
#define SPIN_MARGIN_MIN_NS 10000

typedef struct spin_adapt {
    int64_t period, margin, lo, hi;
    uint32_t n, total;
    uint32_t late[WAKE_BINS];
} spin_adapt_t;

static inline int64_t spin_clock_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static inline void spin_adapt_reset(spin_adapt_t *a, int64_t period_ns, int64_t initial_ns) {
    memset(a, 0, sizeof *a);
    a->period = period_ns;
    a->lo = SPIN_MARGIN_MIN_NS;
    a->hi = period_ns / 10 > a->lo ? period_ns / 10 : a->lo;
    a->margin = initial_ns < a->lo ? a->lo : initial_ns > a->hi ? a->hi : initial_ns;
}

/* Count one wake-up `late_ns` after its target; every 64, the margin from the quantile. */
static inline void spin_adapt_wake(spin_adapt_t *a, int64_t late_ns) {
    int64_t b = late_ns <= 0 ? 0 : late_ns / 1000;
    a->late[b < WAKE_BINS ? b : WAKE_BINS - 1]++;
    a->total++;
    if ((++a->n & 63) != 0) return;
    uint32_t want = (uint32_t)(((uint64_t)a->total * WAKE_QUANTILE_PERMILLE + 999) / 1000), cum = 0;
    int q = 0;
    for (; q < WAKE_BINS - 1; q++) {
        cum += a->late[q];
        if (cum >= want) break;
    }
    int64_t m = (int64_t)(q + 1) * 1000 + WAKE_GUARD_NS;
    a->margin = m < a->lo ? a->lo : m > a->hi ? a->hi : m;
    if (a->total >= WAKE_WINDOW) {
        a->total = 0;
        for (int i = 0; i < WAKE_BINS; i++) a->total += (a->late[i] >>= 1);
    }
}

/* Sleep (absolute, CLOCK_MONOTONIC) until the margin (+ extra_ns) before `release`,
 * measuring the wake-up; returns at once when that time has passed (nothing measured). */
static inline void spin_sleep_before(spin_adapt_t *a, int64_t release, int64_t extra_ns) {
    int64_t wake = release - a->margin - extra_ns;
    if (wake <= spin_clock_ns()) return;
    struct timespec ts = {(time_t)(wake / 1000000000LL), (long)(wake % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0) {}
    spin_adapt_wake(a, spin_clock_ns() - wake);
}

#endif
