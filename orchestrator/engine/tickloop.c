/* rtcosim's compiled tick loop: the hot path of the stepping contract.
 *
 * Contract (README, "The stepping contract"): base step h, tick n at t_n = t0 + n*h.
 * A slave with rate multiple k steps at every tick n with n % k == 0 (and n + k <= n_end)
 * from t_n to t_(n+k). At the start of its step it reads its inputs from the values
 * committed at tick n; its outputs are committed at tick n + k and hold until then.
 *
 * Tick boundary n is processed in two phases:
 *   commit(n): outputs of every step that ends at n go from the slave's pending buffer
 *              into the store (unless the signal is forced by an override);
 *   start(n):  for every slave due at n: connection transfers into its input slots
 *              (unless forced), set inputs, doStep, get outputs into its pending buffer.
 * Between the two phases the caller may apply external writes and overrides ("writes
 * take effect at a tick boundary"). Because every slave reads only committed values
 * and writes only its own pending buffer, the order of slaves inside start(n) cannot
 * change any result.
 *
 * Ownership: the engine copies every array it is given except the store arrays
 * (f64, i64, forced flags), which belong to the caller (numpy, later shared memory)
 * and must outlive the engine. FMU instances belong to the caller's Slave objects.
 *
 * FMI version differences are resolved once, when a slave or batch is added, by
 * choosing an adapter function; the loop itself has no version branches.
 *
 * Interface: every constant, shared struct and exported function is declared in
 * tickloop.h, which the Python side reads through cffi (orchestrator/_build_native.py);
 * change them there, never here alone.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <linux/futex.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <errno.h>
#include <time.h>

#include "tickloop.h" /* every constant, shared struct and exported function */
#include "spin_adapt.h" /* the adaptive spin margin, shared with benchmarks/pacer_floor.c */

/* The TSC, for the per-step costs (see step_clock). */
#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#include <x86intrin.h>
static bool invariant_tsc(void) {
    unsigned a, b, c, d;
    if (!__get_cpuid(0x80000000u, &a, &b, &c, &d) || a < 0x80000007u) return false;
    __get_cpuid(0x80000007u, &a, &b, &c, &d);
    return (d >> 8) & 1; /* constant rate, runs in every C-state */
}
static inline int64_t read_tsc(void) { return (int64_t)__rdtsc(); }
#else
static bool invariant_tsc(void) { return false; }
static inline int64_t read_tsc(void) { return 0; }
#endif


typedef int (*fmi2_io_t)(void *, const uint32_t *, size_t, void *);
typedef int (*fmi3_io_t)(void *, const uint32_t *, size_t, void *, size_t);
typedef int (*fmi2_dostep_t)(void *, double, double, int);
typedef int (*fmi2_boolstat_t)(void *, int, int32_t *);
typedef int (*fmi2_realstat_t)(void *, int, double *);
typedef int (*fmi3_dostep_t)(void *, double, double, bool, bool *, bool *, bool *, double *);

struct tl_engine;

typedef struct batch {
    int (*call)(struct batch *, struct tl_engine *, void *inst);
    void *fn;
    int64_t n;
    uint32_t *vrs;
    int64_t *slots;
    void *wire_buf;
    void *pending; /* outputs only: double* or int64_t* by store */
    int32_t is_f64; /* store of the slots: f64 (Float32/64) or i64 (everything else) */
    int32_t is_str; /* String: each slot starts TL_STR_WORDS words of the i64 store */
} batch_t;

typedef struct {
    int32_t kind;
    int64_t src, dst, map_off, map_n;
    double factor, offset;
} xfer_t;

typedef struct slave {
    void *inst;
    int64_t k;
    int64_t commit_tick; /* tick at which pending outputs commit; -1: none */
    void *fn_step, *fn_bstat, *fn_rstat;
    int (*step)(struct slave *, double t, double h, double *last);
    int n_x, n_in, n_out, n_px;
    xfer_t *x, *px; /* px: applied right after this slave's commit (system outputs) */
    batch_t *in, *out;
    int64_t steps, cost_last_ns, cost_max_ns, cost_total_ns;
    int32_t worker; /* the process that steps it (multi-worker runs) */
    int32_t ended;  /* it ended the simulation after completing a step: it steps no more */
} slave_t;

/* ---- multi-worker hand-off (all in one MAP_SHARED block, see tl_sync_size) ----------
 * Worker 0 coordinates: it commits its own slaves, waits for the other workers' commits
 * that are due at tick n, does every connection transfer, publishes the snapshot, then
 * releases tick n (go = n) and steps its own slaves. Worker w > 0 commits its slaves
 * due at n once go >= n - 1 (so nobody still reads the old values), reports done = n,
 * and steps its slaves due at n once go >= n. Waits spin for spin_ns, then sleep on a
 * futex, so more processes than cores do not starve each other. */
typedef tl_wslot_t wslot_t; /* tickloop.h */
typedef tl_sync_t sync_t;

int64_t tl_sync_size(void) { return (int64_t)sizeof(sync_t); }

void tl_sync_init(sync_t *y) {
    memset(y, 0, sizeof *y);
    y->go = -1;
    y->hist_consumed = -1;
    y->end_go = -1;
    for (int i = 0; i < TL_MAX_WORKERS; i++) y->w[i].done = y->w[i].progress = -1;
}

static inline int64_t now_ns(void);

static void futex_wait(volatile int32_t *addr, int32_t val, int64_t timeout_ns) {
    struct timespec ts = {(time_t)(timeout_ns / 1000000000LL), (long)(timeout_ns % 1000000000LL)};
    syscall(SYS_futex, addr, FUTEX_WAIT, val, &ts, NULL, 0);
}

static void futex_wake(volatile int32_t *addr) { syscall(SYS_futex, addr, FUTEX_WAKE, 0x7fffffff, NULL, NULL, 0); }

static inline void bump(volatile int32_t *word, volatile int32_t *waiters) {
    __atomic_fetch_add(word, 1, __ATOMIC_SEQ_CST);
    if (__atomic_load_n(waiters, __ATOMIC_SEQ_CST)) futex_wake(word);
}

#define RT_SPIN_LEAD_NS 20000 /* the other workers wake this much earlier than the coordinator */
struct tl_engine {
    double *f64;
    int64_t *i64;
    uint8_t *forced_f64, *forced_i64;
    double t0, h;
    int64_t n_end;
    int n_slaves;
    slave_t *s;
    int64_t *maps;
    int64_t n_maps;
    /* observer: a copy of the store after the commit phase of every `every`-th tick */
    double *rec_f64;
    int64_t *rec_i64, *rec_ticks;
    int64_t rec_cap, rec_count, rec_every, n_f64, n_i64;
    /* publisher: the RTDB snapshot, under a seqlock (see rtdb/layout.py) */
    double *pub_f64;
    int64_t *pub_i64;
    volatile uint64_t *pub_seq;
    volatile int32_t *pub_waiters; /* a client sleeps on the futex of seq's low word: wake it */
    volatile int64_t *pub_tick;
    volatile double *pub_time;
    int64_t n_pub_f64, n_pub_i64;
    int64_t *hist;              /* history ring: rows of (tick, f64..., i64...) */
    int64_t hist_cap, hist_words;
    volatile uint64_t *hist_head;
    /* statistics rows (rtdb/layout.py STATS_ROW): row 0 tick turnaround, 1+i slave i */
    tl_stats_row_t *stats;
    volatile int64_t *ticks_done, *misses;
    int32_t fail_slave, fail_status;
    int64_t fail_tick;
    double fail_last_time;
    /* a local slave ended the simulation after completing its step to end_tick (> 0) */
    int64_t end_tick;
    int32_t end_slave;
    double end_last_time;
    sync_t *sync;
    int32_t me, n_workers;
    int64_t spin_ns;
    /* paced: the spin margin before each release, adapted to this process's wake-ups */
    spin_adapt_t adapt;
    /* paced: the deadline misses since the caller last took them (tl_take_misses) */
    int64_t miss_tick[TL_MISS_RING], miss_turnaround[TL_MISS_RING];
    int32_t n_miss;
    int64_t miss_untold; /* misses beyond the ring since the last take: counted only */
    /* manipulator: input profiles written into the store at each tick boundary */
    struct profile *prof;
    int32_t n_prof;
    /* publisher (cont.): the forced flags, copied inside the same seqlock write */
    uint8_t *pub_forced_f64, *pub_forced_i64;
    /* coordinator with remote multi-rate slaves: the store after the commit phase of the
     * last rewind_cap ticks, so a remote slave that ended the simulation part-way through
     * its step (found out after the coordinator went past that tick) ends the run at the
     * tick it reached with the rows a single process gives (see ended_at) */
    double *rewind_f64;
    int64_t *rewind_i64, *rewind_ticks;
    int64_t rewind_cap;
    /* step clock: the TSC where it is invariant (a read costs a fraction of a
     * clock_gettime), scaled by tsc_ns (ns per count, calibrated against CLOCK_MONOTONIC
     * at creation and again from the one monotonic read per tick); 0: CLOCK_MONOTONIC */
    double tsc_ns;
    int64_t cal_ns, cal_tsc;
};
typedef struct tl_engine engine_t;

/* An input profile (scenario or replay): breakpoints in tick units, values; mode 0
 * interpolates linearly, mode 1 holds each value until the next breakpoint. Written
 * at the start phase of every tick, before the transfers, unless the signal is forced. */
typedef struct profile {
    int32_t is_f64, mode; /* mode: 0 linear, 1 hold; +2: forcing (a replay in place of the source) */
    int64_t slot, n, cursor;
    double *pos, *val;
} profile_t;

static void step_clock_init(struct tl_engine *e) {
    e->tsc_ns = 0;
    if (!invariant_tsc()) return;
    int64_t n0 = now_ns(), c0 = read_tsc(), n1, c1;
    do { n1 = now_ns(); c1 = read_tsc(); } while (n1 - n0 < 200000);
    if (c1 <= c0) return;
    e->cal_ns = n0;
    e->cal_tsc = c0;
    e->tsc_ns = (double)(n1 - n0) / (double)(c1 - c0);
}
static inline int64_t step_clock(const struct tl_engine *e) { return e->tsc_ns > 0 ? read_tsc() : now_ns(); }
static inline int64_t step_ns(const struct tl_engine *e, int64_t d) {
    return e->tsc_ns > 0 ? (int64_t)((double)d * e->tsc_ns) : d;
}
static inline int64_t step_clock_to_ns(const struct tl_engine *e, int64_t c) {
    return e->tsc_ns > 0 ? e->cal_ns + (int64_t)((double)(c - e->cal_tsc) * e->tsc_ns) : c;
}
static inline void step_clock_refine(struct tl_engine *e, int64_t mono_ns) {
    if (e->tsc_ns > 0 && mono_ns - e->cal_ns > 100000000LL) { /* a long baseline: a precise scale */
        int64_t dc = read_tsc() - e->cal_tsc;
        if (dc > 0) e->tsc_ns = (double)(mono_ns - e->cal_ns) / (double)dc;
    }
}

static inline int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}


/* Calibrate the step clock: 200 us of both clocks side by side. */
static void step_clock_init(struct tl_engine *e);
/* The step clock in its own units (TSC counts or ns), and a duration in them as ns. */
static inline int64_t step_clock(const struct tl_engine *e);
static inline int64_t step_ns(const struct tl_engine *e, int64_t d);
static inline int64_t step_clock_to_ns(const struct tl_engine *e, int64_t c);
/* Refine the scale from a monotonic reading taken anyway (once per tick). */
static inline void step_clock_refine(struct tl_engine *e, int64_t mono_ns);

/* Sleep on the monotonic clock until the absolute time t_ns (no-op if it has passed). */
static void sleep_until(int64_t t_ns) {
    if (t_ns <= now_ns()) return;
    struct timespec ts = {(time_t)(t_ns / 1000000000LL), (long)(t_ns % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0) {}
}

/* ---- statistics rows (tl_stats_row_t, tickloop.h) ---------------------------------- */
static inline int hist_bin(int64_t ns) {
    enum { SUB = 1 << TL_HIST_SUB_BITS };
    if (ns < SUB) return ns < 0 ? 0 : (int)ns;
    int msb = 63 - __builtin_clzll((unsigned long long)ns);
    int b = msb * SUB + (int)((ns >> (msb - TL_HIST_SUB_BITS)) & (SUB - 1));
    return b > TL_HIST_BINS - 1 ? TL_HIST_BINS - 1 : b;
}

static inline void stat_add(tl_stats_row_t *row, int64_t ns) {
    if (!row) return;
    if (row->count == 0 || ns < row->min) row->min = ns;
    if (ns > row->max) row->max = ns;
    row->count++;
    row->last = ns;
    row->sum += ns;
    row->hist[hist_bin(ns)]++;
}

/* ---- value batches: gather/scatter between the store and the FMU's typed arrays ---- */
#define STORE_PTR_f64(e) ((e)->f64)
#define STORE_PTR_i64(e) ((e)->i64)
#define DEF_IO(NAME, T, ST, STORE)                                                              \
    static __attribute__((unused)) int set2_##NAME(batch_t *b, engine_t *e, void *inst) {                              \
        T *w = (T *)b->wire_buf;                                                                \
        const ST *s = STORE_PTR_##STORE(e);                                                     \
        for (int64_t i = 0; i < b->n; i++) w[i] = (T)s[b->slots[i]];                            \
        return ((fmi2_io_t)b->fn)(inst, b->vrs, (size_t)b->n, w);                                \
    }                                                                                           \
    static __attribute__((unused)) int set3_##NAME(batch_t *b, engine_t *e, void *inst) {                              \
        T *w = (T *)b->wire_buf;                                                                \
        const ST *s = STORE_PTR_##STORE(e);                                                     \
        for (int64_t i = 0; i < b->n; i++) w[i] = (T)s[b->slots[i]];                            \
        return ((fmi3_io_t)b->fn)(inst, b->vrs, (size_t)b->n, w, (size_t)b->n);                 \
    }                                                                                           \
    static __attribute__((unused)) int get2_##NAME(batch_t *b, engine_t *e, void *inst) {                              \
        (void)e;                                                                                \
        int st = ((fmi2_io_t)b->fn)(inst, b->vrs, (size_t)b->n, b->wire_buf);                    \
        const T *w = (const T *)b->wire_buf;                                                    \
        ST *p = (ST *)b->pending;                                                               \
        for (int64_t i = 0; i < b->n; i++) p[i] = (ST)w[i];                                     \
        return st;                                                                              \
    }                                                                                           \
    static __attribute__((unused)) int get3_##NAME(batch_t *b, engine_t *e, void *inst) {                              \
        (void)e;                                                                                \
        int st = ((fmi3_io_t)b->fn)(inst, b->vrs, (size_t)b->n, b->wire_buf, (size_t)b->n);      \
        const T *w = (const T *)b->wire_buf;                                                    \
        ST *p = (ST *)b->pending;                                                               \
        for (int64_t i = 0; i < b->n; i++) p[i] = (ST)w[i];                                     \
        return st;                                                                              \
    }

DEF_IO(f64, double, double, f64)
DEF_IO(f32, float, double, f64)
DEF_IO(i8, int8_t, int64_t, i64)
DEF_IO(u8, uint8_t, int64_t, i64)
DEF_IO(i16, int16_t, int64_t, i64)
DEF_IO(u16, uint16_t, int64_t, i64)
DEF_IO(i32, int32_t, int64_t, i64)
DEF_IO(u32, uint32_t, int64_t, i64)
DEF_IO(i64, int64_t, int64_t, i64)
DEF_IO(u64, uint64_t, int64_t, i64) /* bit pattern: uint64 round-trips exactly */
DEF_IO(b8, bool, int64_t, i64)

#define STR_BYTES (8 * TL_STR_WORDS)
static inline const char *str_at(const engine_t *e, int64_t slot) { return (const char *)&e->i64[slot]; }
static int set2_str(batch_t *b, engine_t *e, void *inst) {
    const char **w = (const char **)b->wire_buf;
    for (int64_t i = 0; i < b->n; i++) w[i] = str_at(e, b->slots[i]);
    return ((fmi2_io_t)b->fn)(inst, b->vrs, (size_t)b->n, w);
}
static int set3_str(batch_t *b, engine_t *e, void *inst) {
    const char **w = (const char **)b->wire_buf;
    for (int64_t i = 0; i < b->n; i++) w[i] = str_at(e, b->slots[i]);
    return ((fmi3_io_t)b->fn)(inst, b->vrs, (size_t)b->n, w, (size_t)b->n);
}
/* The FMU owns the strings it returns only until its next call: copy them at once into
 * the pending words (STR_BYTES per value, zero-filled, so the words compare equal
 * whenever the texts do). A longer value fails the step: never truncated silently. */
static int keep_strings(batch_t *b) {
    const char **w = (const char **)b->wire_buf;
    char *p = (char *)b->pending;
    for (int64_t i = 0; i < b->n; i++) {
        const char *v = w[i] ? w[i] : "";
        size_t len = strnlen(v, STR_BYTES);
        if (len >= STR_BYTES) return TL_ST_STR_TOO_LONG;
        memset(p + i * STR_BYTES, 0, STR_BYTES);
        memcpy(p + i * STR_BYTES, v, len);
    }
    return TL_ST_OK;
}
static int get2_str(batch_t *b, engine_t *e, void *inst) {
    (void)e;
    int st = ((fmi2_io_t)b->fn)(inst, b->vrs, (size_t)b->n, b->wire_buf);
    if (st <= 1 && keep_strings(b) != TL_ST_OK) return TL_ST_STR_TOO_LONG;
    return st;
}
static int get3_str(batch_t *b, engine_t *e, void *inst) {
    (void)e;
    int st = ((fmi3_io_t)b->fn)(inst, b->vrs, (size_t)b->n, b->wire_buf, (size_t)b->n);
    if (st <= 1 && keep_strings(b) != TL_ST_OK) return TL_ST_STR_TOO_LONG;
    return st;
}

typedef int (*io_fn)(batch_t *, engine_t *, void *);
static const io_fn SET2[TL_WIRE_COUNT] = {[TL_WIRE_F64] = set2_f64, [TL_WIRE_I32] = set2_i32, [TL_WIRE_BOOL2] = set2_i32,
                                    [TL_WIRE_STR] = set2_str};
static const io_fn GET2[TL_WIRE_COUNT] = {[TL_WIRE_F64] = get2_f64, [TL_WIRE_I32] = get2_i32, [TL_WIRE_BOOL2] = get2_i32,
                                    [TL_WIRE_STR] = get2_str};
static const io_fn SET3[TL_WIRE_COUNT] = {set3_f64, set3_f32, set3_i8, set3_u8, set3_i16, set3_u16, set3_i32,
                                    set3_u32, set3_i64, set3_u64, set3_b8, NULL, set3_str};
static const io_fn GET3[TL_WIRE_COUNT] = {get3_f64, get3_f32, get3_i8, get3_u8, get3_i16, get3_u16, get3_i32,
                                    get3_u32, get3_i64, get3_u64, get3_b8, NULL, get3_str};
static const size_t WIRE_SIZE[TL_WIRE_COUNT] = {8, 4, 1, 1, 2, 2, 4, 4, 8, 8, sizeof(bool), 4, sizeof(char *)};

/* ---- doStep adapters: map each version's way of ending a run onto TL_ST_TERMINATED ---- */
/* An FMI 2 doStep returned Discard: did the FMU terminate (fmi2Terminated)? */
static int step2_discarded(slave_t *s, double t, double *last) {
    int st = TL_ST_DISCARD;
    if (s->fn_bstat) {
        int32_t terminated = 0;
        if (((fmi2_boolstat_t)s->fn_bstat)(s->inst, 3 /* fmi2Terminated */, &terminated) == 0 && terminated) {
            *last = t;
            if (s->fn_rstat) ((fmi2_realstat_t)s->fn_rstat)(s->inst, 2 /* fmi2LastSuccessfulTime */, last);
            return TL_ST_TERMINATED;
        }
    }
    return st;
}

static int step2(slave_t *s, double t, double h, double *last) {
    int st = ((fmi2_dostep_t)s->fn_step)(s->inst, t, h, 1);
    return st == TL_ST_DISCARD ? step2_discarded(s, t, last) : st;
}

static int step3(slave_t *s, double t, double h, double *last) {
    bool event = false, terminate = false, early = false;
    *last = t + h;
    int st = ((fmi3_dostep_t)s->fn_step)(s->inst, t, h, true, &event, &terminate, &early, last);
    if (terminate && st <= TL_ST_WARNING) return TL_ST_TERMINATED;
    return st;
}

/* ---- construction ------------------------------------------------------------------ */
tl_engine_t *tl_create(double t0, double h, int64_t n_end, double *f64, int64_t *i64, uint8_t *forced_f64,
                       uint8_t *forced_i64, int32_t n_slaves) {
    engine_t *e = calloc(1, sizeof *e);
    if (!e) return NULL;
    e->t0 = t0;
    e->h = h;
    e->n_end = n_end;
    e->f64 = f64;
    e->i64 = i64;
    e->forced_f64 = forced_f64;
    e->forced_i64 = forced_i64;
    e->n_slaves = n_slaves;
    e->s = calloc((size_t)(n_slaves > 0 ? n_slaves : 1), sizeof(slave_t));
    if (!e->s) { free(e); return NULL; }
    e->fail_slave = -1;
    step_clock_init(e);
    return e;
}

void tl_set_end(engine_t *e, int64_t n_end) { e->n_end = n_end; }

int32_t tl_set_slave(engine_t *e, int32_t idx, void *inst, int64_t k, int32_t version, void *fn_step,
                     void *fn_bstat, void *fn_rstat) {
    if (idx < 0 || idx >= e->n_slaves || k < 1 || (version != 2 && version != 3)) return TL_EARG;
    slave_t *s = &e->s[idx];
    s->inst = inst;
    s->k = k;
    s->commit_tick = -1;
    s->fn_step = fn_step;
    s->fn_bstat = fn_bstat;
    s->fn_rstat = fn_rstat;
    s->step = version == 3 ? step3 : step2;
    return TL_OK;
}

/* A slave stepped by another worker process: only its rate matters here. */
int32_t tl_set_remote_slave(engine_t *e, int32_t idx, int64_t k, int32_t worker) {
    if (idx < 0 || idx >= e->n_slaves || k < 1 || worker < 0 || worker >= TL_MAX_WORKERS) return TL_EARG;
    slave_t *s = &e->s[idx];
    memset(s, 0, sizeof *s);
    s->k = k;
    s->commit_tick = -1;
    s->worker = worker;
    return TL_OK;
}

void tl_set_sync(engine_t *e, sync_t *y, int32_t me, int32_t n_workers, int64_t spin_ns) {
    e->sync = y;
    e->me = me;
    e->n_workers = n_workers;
    e->spin_ns = spin_ns;
    for (int i = 0; i < e->n_slaves; i++)
        if (e->s[i].inst) e->s[i].worker = me;
}

/* How early a waiter wakes before another worker's step should end (as fast as possible;
 * paced runs use the real-time spin margin): about twice the 90th percentile of the timer
 * wake-up latency measured on the project's VMs (rt.spin_margin_ns: 59 us) */
#define PREDICTED_WAKE_EARLY_NS 60000

static inline bool due(const engine_t *e, const slave_t *s, int64_t n);

/* Waiting for worker w: how long until w should be through the steps of its current tick
 * (the current step's start plus its slave's last cost, plus the last cost of each of w's
 * slaves due at that tick after it: slaves step in index order), from the shared
 * statistics rows, in ns; <= 0 when w is in no step or a cost is not known (no shared
 * statistics, a first step). A racy read is harmless: a wrong guess only moves when the
 * waiter sleeps, never what it sees. */
static int64_t step_remaining_ns(const engine_t *e, int w, int64_t now) {
    const wslot_t *ws = &e->sync->w[w];
    int64_t started = ws->step_started_ns, tick = ws->cur_tick;
    int32_t i = ws->cur_slave;
    if (!started || !e->stats || i < 0 || i >= e->n_slaves || e->s[i].inst) return 0;
    int64_t left = started + e->stats[1 + i].last - now;
    for (int j = i + 1; j < e->n_slaves; j++) {
        const slave_t *s = &e->s[j];
        if (s->worker == w && !s->inst && due(e, s, tick)) {
            if (e->stats[1 + j].last <= 0) return 0;
            left += e->stats[1 + j].last;
        }
    }
    return left;
}

/* The futex timeout of a waiter on worker w (w < 0: none) at time t: the default 2 ms, or,
 * while w is in a step of known cost, until a wake-up latency before that step should end;
 * *early is then set to that latency (the waiter spins again from its wake-up for that long
 * plus spin_ns), else to -1. So a hand-off landing on time is seen spinning, not after a
 * futex wake-up (tens of us on a VM, on the critical path of every tick: see
 * benchmarks/RESULTS.md, parallel.py). Not with spin_ns 0 (workers sharing a core). */
static int64_t wait_timeout_ns(const engine_t *e, int w, int64_t t, int64_t *early) {
    *early = -1;
    if (w < 0 || e->spin_ns <= 0) return 2000000;
    int64_t lead = e->sync->rt_period > 0 ? e->sync->rt_spin : PREDICTED_WAKE_EARLY_NS;
    int64_t remaining = step_remaining_ns(e, w, t);
    if (remaining <= lead + e->spin_ns) return 2000000;
    *early = lead;
    return remaining - lead < 2000000 ? remaining - lead : 2000000;
}

/* Wait until *value >= target, or stop / a failed worker: spin until spin_ns from now or
 * until spin_until_at_least (absolute, whichever is later), then sleep on the futex.
 * predict: the worker that will move *value (its steps time the sleep, see
 * wait_timeout_ns), or -1. Returns 0, or -1 to give up. */
static int wait_ge_spin(engine_t *e, volatile int64_t *value, int64_t target, volatile int32_t *futex,
                        volatile int32_t *waiters, bool watch_workers, int predict, int64_t spin_until_at_least) {
    sync_t *y = e->sync;
    int64_t spin_until = now_ns() + e->spin_ns;
    if (spin_until_at_least > spin_until) spin_until = spin_until_at_least;
    for (;;) {
        if (__atomic_load_n(value, __ATOMIC_ACQUIRE) >= target) return 0;
        if (y->stop) return -1;
        if (watch_workers)
            for (int w = 0; w < e->n_workers; w++)
                if (y->w[w].state == TL_WORKER_FAILED || y->w[w].state == TL_WORKER_TERMINATED) return -1;
        int64_t t = now_ns(), early;
        if (t < spin_until) continue;
        int64_t timeout = wait_timeout_ns(e, predict, t, &early);
        int32_t seen = __atomic_load_n(futex, __ATOMIC_SEQ_CST);
        __atomic_fetch_add(waiters, 1, __ATOMIC_SEQ_CST);
        if (__atomic_load_n(value, __ATOMIC_ACQUIRE) < target && !y->stop) futex_wait(futex, seen, timeout);
        __atomic_fetch_sub(waiters, 1, __ATOMIC_SEQ_CST);
        if (early >= 0) spin_until = now_ns() + early + e->spin_ns;
    }
}

static int wait_ge(engine_t *e, volatile int64_t *value, int64_t target, volatile int32_t *futex,
                   volatile int32_t *waiters, bool watch_workers, int predict) {
    return wait_ge_spin(e, value, target, futex, waiters, watch_workers, predict, 0);
}

static inline bool commits_at(const engine_t *e, const slave_t *s, int64_t n) {
    return n >= s->k && n % s->k == 0 && n <= e->n_end;
}

/* Coordinator: wait until worker w has made its commits of tick n, or reports that one of
 * its slaves ended the simulation at a tick <= n (its commit then waits for end_go).
 * Spins for spin_ns, then sleeps on the futex, timed by w's step (wait_timeout_ns). */
static int wait_commit_or_end(engine_t *e, int w, int64_t n) {
    sync_t *y = e->sync;
    volatile int64_t *done = &y->w[w].done, *end = &y->w[w].end_tick;
    int64_t spin_until = now_ns() + e->spin_ns;
    for (;;) {
        if (__atomic_load_n(done, __ATOMIC_ACQUIRE) >= n) return 0;
        int64_t m = __atomic_load_n(end, __ATOMIC_ACQUIRE);
        if (m > 0 && m <= n) return 0;
        if (y->stop) return -1;
        for (int v = 0; v < e->n_workers; v++)
            if (y->w[v].state == TL_WORKER_FAILED || y->w[v].state == TL_WORKER_TERMINATED) return -1;
        int64_t t = now_ns(), early;
        if (t < spin_until) continue;
        int64_t timeout = wait_timeout_ns(e, w, t, &early);
        int32_t seen = __atomic_load_n(&y->done_futex, __ATOMIC_SEQ_CST);
        __atomic_fetch_add(&y->done_waiters, 1, __ATOMIC_SEQ_CST);
        if (__atomic_load_n(done, __ATOMIC_ACQUIRE) < n && __atomic_load_n(end, __ATOMIC_ACQUIRE) <= 0 && !y->stop)
            futex_wait(&y->done_futex, seen, timeout);
        __atomic_fetch_sub(&y->done_waiters, 1, __ATOMIC_SEQ_CST);
        if (early >= 0) spin_until = now_ns() + early + e->spin_ns;
    }
}

/* dir 0: input batch (set before the step); dir 1: output batch (get after the step). */
int32_t tl_add_batch(engine_t *e, int32_t idx, int32_t dir, int32_t version, int32_t wire, void *fn, int64_t n,
                     const uint32_t *vrs, const int64_t *slots) {
    if (idx < 0 || idx >= e->n_slaves || wire < 0 || wire >= TL_WIRE_COUNT || n <= 0) return TL_EARG;
    const io_fn *table = version == 3 ? (dir ? GET3 : SET3) : (dir ? GET2 : SET2);
    if (!table[wire]) return TL_ENOADAPTER;
    slave_t *s = &e->s[idx];
    batch_t **list = dir ? &s->out : &s->in;
    int *count = dir ? &s->n_out : &s->n_in;
    batch_t *grown = realloc(*list, (size_t)(*count + 1) * sizeof(batch_t));
    if (!grown) return TL_ENOMEM;
    *list = grown;
    batch_t *b = &(*list)[(*count)++];
    memset(b, 0, sizeof *b);
    b->call = table[wire];
    b->fn = fn;
    b->n = n;
    b->vrs = malloc((size_t)n * sizeof(uint32_t));
    b->slots = malloc((size_t)n * sizeof(int64_t));
    memcpy(b->vrs, vrs, (size_t)n * sizeof(uint32_t));
    memcpy(b->slots, slots, (size_t)n * sizeof(int64_t));
    b->wire_buf = calloc((size_t)n, WIRE_SIZE[wire]);
    b->pending = dir ? calloc((size_t)n, wire == TL_WIRE_STR ? STR_BYTES : 8) : NULL;
    b->is_f64 = (wire == TL_WIRE_F64 || wire == TL_WIRE_F32);
    b->is_str = wire == TL_WIRE_STR;
    return (b->vrs && b->slots && b->wire_buf && (b->pending || !dir)) ? TL_OK : TL_ENOMEM;
}

/* phase 0: before the slave's step (its inputs); phase 1: after its commit. */
int32_t tl_add_xfer(engine_t *e, int32_t idx, int32_t phase, int32_t kind, int64_t src, int64_t dst,
                    double factor, double offset, int64_t map_off, int64_t map_n) {
    if (idx < 0 || idx >= e->n_slaves || kind < TL_X_LIN_F64 || kind > TL_X_COPY_STR) return TL_EARG;
    slave_t *s = &e->s[idx];
    xfer_t **list = phase ? &s->px : &s->x;
    int *count = phase ? &s->n_px : &s->n_x;
    xfer_t *grown = realloc(*list, (size_t)(*count + 1) * sizeof(xfer_t));
    if (!grown) return TL_ENOMEM;
    *list = grown;
    xfer_t *x = &(*list)[(*count)++];
    x->kind = kind;
    x->src = src;
    x->dst = dst;
    x->factor = factor;
    x->offset = offset;
    x->map_off = map_off;
    x->map_n = map_n;
    return TL_OK;
}

/* Mapping tables for TL_X_MAP_I64: flat (from, to) pairs, referenced by offset. */
int32_t tl_set_maps(engine_t *e, const int64_t *pairs, int64_t n_pairs) {
    free(e->maps);
    e->maps = malloc((size_t)(n_pairs > 0 ? n_pairs : 1) * 2 * sizeof(int64_t));
    if (!e->maps) return TL_ENOMEM;
    if (n_pairs > 0) memcpy(e->maps, pairs, (size_t)n_pairs * 2 * sizeof(int64_t));
    e->n_maps = n_pairs;
    return TL_OK;
}

int32_t tl_add_profile(engine_t *e, int32_t is_f64, int64_t slot, int32_t mode, int64_t n, const double *pos,
                       const double *val) {
    if (n < 1 || slot < 0) return TL_EARG;
    profile_t *grown = realloc(e->prof, (size_t)(e->n_prof + 1) * sizeof(profile_t));
    if (!grown) return TL_ENOMEM;
    e->prof = grown;
    profile_t *p = &e->prof[e->n_prof++];
    p->is_f64 = is_f64;
    p->mode = mode;
    p->slot = slot;
    p->n = n;
    p->cursor = 0;
    p->pos = malloc((size_t)n * sizeof(double));
    p->val = malloc((size_t)n * sizeof(double));
    memcpy(p->pos, pos, (size_t)n * sizeof(double));
    memcpy(p->val, val, (size_t)n * sizeof(double));
    return TL_OK;
}

static void apply_profiles(engine_t *e, int64_t n) {
    double x = (double)n;
    for (int i = 0; i < e->n_prof; i++) {
        profile_t *p = &e->prof[i];
        if (!(p->mode & 2) && (p->is_f64 ? e->forced_f64 : e->forced_i64)[p->slot]) continue;
        if (p->cursor > 0 && p->pos[p->cursor] > x + 1e-9) p->cursor = 0; /* went back (a new run) */
        while (p->cursor + 1 < p->n && p->pos[p->cursor + 1] <= x + 1e-9) p->cursor++;
        int64_t c = p->cursor;
        double v;
        if (x <= p->pos[0] || c + 1 >= p->n || (p->mode & 1))
            v = (x < p->pos[0] - 1e-9) ? p->val[0] : p->val[c];
        else
            v = p->val[c] + (p->val[c + 1] - p->val[c]) * (x - p->pos[c]) / (p->pos[c + 1] - p->pos[c]);
        if (p->is_f64) e->f64[p->slot] = v;
        else e->i64[p->slot] = (int64_t)(v < 0 ? v - 0.5 : v + 0.5);
    }
}

void tl_destroy(engine_t *e) {
    if (!e) return;
    for (int i = 0; i < e->n_prof; i++) { free(e->prof[i].pos); free(e->prof[i].val); }
    free(e->prof);
    for (int i = 0; i < e->n_slaves; i++) {
        slave_t *s = &e->s[i];
        for (int j = 0; j < s->n_in; j++) { free(s->in[j].vrs); free(s->in[j].slots); free(s->in[j].wire_buf); }
        for (int j = 0; j < s->n_out; j++) {
            free(s->out[j].vrs); free(s->out[j].slots); free(s->out[j].wire_buf); free(s->out[j].pending);
        }
        free(s->in); free(s->out); free(s->x); free(s->px);
    }
    free(e->s);
    free(e->maps);
    free(e->rewind_f64);
    free(e->rewind_i64);
    free(e->rewind_ticks);
    free(e);
}

/* ---- the two phases of a tick boundary --------------------------------------------- */
static inline __attribute__((always_inline)) void transfer(engine_t *e, const xfer_t *list, int count);

static void commit_slave(engine_t *e, slave_t *s) {
    for (int j = 0; j < s->n_out; j++) {
        batch_t *b = &s->out[j];
        if (b->is_str) {
            const char *p = (const char *)b->pending;
            for (int64_t i = 0; i < b->n; i++)
                if (!e->forced_i64[b->slots[i]]) memcpy(&e->i64[b->slots[i]], p + i * STR_BYTES, STR_BYTES);
        } else if (b->is_f64) {
            const double *p = (const double *)b->pending;
            for (int64_t i = 0; i < b->n; i++)
                if (!e->forced_f64[b->slots[i]]) e->f64[b->slots[i]] = p[i];
        } else {
            const int64_t *p = (const int64_t *)b->pending;
            for (int64_t i = 0; i < b->n; i++)
                if (!e->forced_i64[b->slots[i]]) e->i64[b->slots[i]] = p[i];
        }
    }
    s->commit_tick = -1;
    if (s->n_px) transfer(e, s->px, s->n_px);
}

void tl_commit(engine_t *e, int64_t n) {
    for (int i = 0; i < e->n_slaves; i++)
        if (e->s[i].commit_tick == n) commit_slave(e, &e->s[i]);
}

/* Coordinator: wait for every other worker whose slaves commit at tick n. */
static int wait_remote_commits(engine_t *e, int64_t n) {
    if (!e->sync) return 0;
    for (int i = 0; i < e->n_slaves; i++) {
        slave_t *s = &e->s[i];
        if (s->worker != e->me && commits_at(e, s, n))
            if (wait_commit_or_end(e, s->worker, n)) return -1;
    }
    return 0;
}

/* Collect a failure reported by another worker (or a stop) into fail_*. */
static void take_remote_fail(engine_t *e) {
    sync_t *y = e->sync;
    for (int w = 0; w < e->n_workers; w++)
        if (y->w[w].state == TL_WORKER_FAILED || y->w[w].state == TL_WORKER_TERMINATED) {
            e->fail_slave = y->w[w].fail_slave;
            e->fail_status = y->w[w].fail_status;
            e->fail_tick = y->w[w].fail_tick;
            e->fail_last_time = y->w[w].fail_last_time;
            return;
        }
    e->fail_slave = -1;
    e->fail_status = -1; /* stopped from outside */
    e->fail_tick = -1;
}

/* Observer buffer: rows of the whole store, one per recorded tick. The caller owns the
 * buffers and drains them (tl_rec_take) before they fill; tl_run stops at a full buffer
 * rather than drop a row (back-pressure policy: block the run, never lose data). */
void tl_set_recorder(engine_t *e, double *rec_f64, int64_t *rec_i64, int64_t *rec_ticks, int64_t cap,
                     int64_t every, int64_t n_f64, int64_t n_i64) {
    e->rec_f64 = rec_f64;
    e->rec_i64 = rec_i64;
    e->rec_ticks = rec_ticks;
    e->rec_cap = cap;
    e->rec_every = every > 0 ? every : 1;
    e->rec_count = 0;
    e->n_f64 = n_f64;
    e->n_i64 = n_i64;
}

void tl_record(engine_t *e, int64_t n) {
    if (!e->rec_cap || n % e->rec_every != 0 || e->rec_count >= e->rec_cap) return;
    int64_t r = e->rec_count++;
    memcpy(e->rec_f64 + r * e->n_f64, e->f64, (size_t)e->n_f64 * sizeof(double));
    memcpy(e->rec_i64 + r * e->n_i64, e->i64, (size_t)e->n_i64 * sizeof(int64_t));
    e->rec_ticks[r] = n;
}

int64_t tl_rec_take(engine_t *e) {
    int64_t n = e->rec_count;
    e->rec_count = 0;
    return n;
}

static inline __attribute__((always_inline)) void transfer(engine_t *e, const xfer_t *list, int count) {
    for (int j = 0; j < count; j++) {
        const xfer_t *x = &list[j];
        if (x->kind == TL_X_LIN_F64) { /* the common case, ahead of the switch */
            if (!e->forced_f64[x->dst]) e->f64[x->dst] = e->f64[x->src] * x->factor + x->offset;
            continue;
        }
        switch (x->kind) {
        case TL_X_LIN_F64:
            if (!e->forced_f64[x->dst]) e->f64[x->dst] = e->f64[x->src] * x->factor + x->offset;
            break;
        case TL_X_I64_TO_F64:
            if (!e->forced_f64[x->dst]) e->f64[x->dst] = (double)e->i64[x->src] * x->factor + x->offset;
            break;
        case TL_X_COPY_I64:
            if (!e->forced_i64[x->dst]) e->i64[x->dst] = e->i64[x->src];
            break;
        case TL_X_LIN_I64:
            if (!e->forced_i64[x->dst]) {
                double v = (double)e->i64[x->src] * x->factor + x->offset;
                e->i64[x->dst] = (int64_t)(v < 0 ? v - 0.5 : v + 0.5);
            }
            break;
        case TL_X_COPY_STR:
            if (!e->forced_i64[x->dst]) memmove(&e->i64[x->dst], &e->i64[x->src], STR_BYTES);
            break;
        case TL_X_MAP_I64:
            if (!e->forced_i64[x->dst]) {
                int64_t v = e->i64[x->src];
                for (int64_t m = 0; m < x->map_n; m++)
                    if (e->maps[2 * (x->map_off + m)] == v) { v = e->maps[2 * (x->map_off + m) + 1]; break; }
                e->i64[x->dst] = v;
            }
            break;
        }
    }
}

/* The tick m in (n, n + k] a terminating step reached: lastSuccessfulTime within 1e-9
 * (relative) of t_m (a rate-k slave may end part-way through its step, on a base tick);
 * -1 when it ended anywhere else (its start, or between ticks): then the run ends at the
 * tick the step began, dropping the step (TL_ST_TERMINATED). */
static int64_t reached_tick(const engine_t *e, const slave_t *s, int64_t n, double last) {
    double steps = (last - e->t0) / e->h;
    if (!(steps > (double)n && steps < (double)(n + s->k) + 0.5)) return -1;
    int64_t m = (int64_t)(steps + 0.5);
    if (m <= n || m > n + s->k) return -1;
    double t_m = e->t0 + (double)m * e->h;
    double tol = 1e-9 * (t_m < 0 ? (-t_m > 1.0 ? -t_m : 1.0) : (t_m > 1.0 ? t_m : 1.0));
    double d = last - t_m;
    return (d <= tol && d >= -tol) ? m : -1;
}

/* The FMI 2 Float64 batches and the FMI 2 doStep are the common case: called directly
 * (inlined) rather than through the adapter pointer; any other adapter goes through it. */
static inline __attribute__((always_inline)) int call_batch(batch_t *b, engine_t *e, void *inst) {
    if (b->call == set2_f64) {
        double *w = (double *)b->wire_buf;
        const double *store = e->f64;
        for (int64_t i = 0; i < b->n; i++) w[i] = store[b->slots[i]];
        return ((fmi2_io_t)b->fn)(inst, b->vrs, (size_t)b->n, w);
    }
    if (b->call == get2_f64) { /* Float64 on the wire and in the store: straight into pending */
        return ((fmi2_io_t)b->fn)(inst, b->vrs, (size_t)b->n, b->pending);
    }
    return b->call(b, e, inst);
}

/* Step slave s from tick n. *clock holds the last reading of the step clock (the end of
 * the previous step, or the start of the tick; TSC counts or ns, see step_clock) and is
 * advanced to the end of this one: one clock read per step, and the step's cost
 * (inputs, doStep, outputs) is the gap between the two reads. */
static inline __attribute__((always_inline)) int start_slave(engine_t *e, slave_t *s, int64_t n, int64_t *clock) {
    int st;
    for (int j = 0; j < s->n_in; j++)
        if ((st = call_batch(&s->in[j], e, s->inst)) > TL_ST_WARNING) return st;
    double t = e->t0 + (double)n * e->h; /* from the tick count, never summed */
    double last = t;
    double hk = (double)s->k * e->h;
    if (s->step == step2) { /* FMI 2: the direct call; only a Discard needs the adapter */
        st = ((fmi2_dostep_t)s->fn_step)(s->inst, t, hk, 1);
        if (st == TL_ST_DISCARD) st = step2_discarded(s, t, &last);
    } else {
        st = s->step(s, t, hk, &last);
    }
    e->fail_last_time = last;
    int64_t m = st == TL_ST_TERMINATED ? reached_tick(e, s, n, last) : -1;
    bool ended = m > 0;
    if (st > TL_ST_WARNING && !ended) return st;
    for (int j = 0; j < s->n_out; j++)
        if ((st = call_batch(&s->out[j], e, s->inst)) > TL_ST_WARNING) return st;
    int64_t now = step_clock(e);
    int64_t cost = step_ns(e, now - *clock);
    *clock = now;
    if (e->stats) { /* the statistics row keeps steps, last, max and total itself */
        stat_add(&e->stats[1 + (s - e->s)], cost);
    } else {
        s->cost_last_ns = cost;
        s->cost_total_ns += cost;
        if (cost > s->cost_max_ns) s->cost_max_ns = cost;
        s->steps++;
    }
    s->commit_tick = ended ? m : n + s->k;
    if (ended) { /* the step commits at the tick it reached; the run ends there */
        s->ended = 1;
        if (e->end_tick <= 0 || m < e->end_tick) {
            e->end_tick = m;
            e->end_slave = (int32_t)(s - e->s);
            e->end_last_time = last;
        }
    }
    return TL_ST_OK;
}

/* After the commits of tick n (and the other workers' ones): has a slave ended the
 * simulation at a tick <= n? Then fail_* say who and where (TL_ST_ENDED). The earliest
 * end tick wins, then the lowest slave index, so no order of workers matters. */
static bool ended_at(engine_t *e, int64_t n) {
    int64_t best = e->end_tick > 0 && e->end_tick <= n ? e->end_tick : 0;
    int32_t who = best ? e->end_slave : -1;
    double last = e->end_last_time;
    if (e->sync)
        for (int w = 0; w < e->n_workers; w++) {
            int64_t m = __atomic_load_n(&e->sync->w[w].end_tick, __ATOMIC_ACQUIRE);
            if (m > 0 && m <= n && (!best || m < best || (m == best && e->sync->w[w].fail_slave < who))) {
                best = m;
                who = e->sync->w[w].fail_slave;
                last = e->sync->w[w].fail_last_time;
            }
        }
    if (!best) return false;
    if (e->sync && !(e->end_tick > 0 && e->end_tick == best)) {
        /* a remote slave ended at best: if this coordinator went past it (it learnt of the
         * end late), put the store back as it was after best's commits and drop the
         * history rows from best on; then let that worker commit its completed step */
        sync_t *y = e->sync;
        if (best < n) {
            int64_t slot = e->rewind_cap ? best % e->rewind_cap : 0;
            if (e->rewind_cap && e->rewind_ticks[slot] == best) {
                memcpy(e->f64, e->rewind_f64 + slot * e->n_pub_f64, (size_t)e->n_pub_f64 * sizeof(double));
                memcpy(e->i64, e->rewind_i64 + slot * e->n_pub_i64, (size_t)e->n_pub_i64 * sizeof(int64_t));
                if (e->hist) __atomic_store_n(e->hist_head, *e->hist_head - (uint64_t)(n - best), __ATOMIC_RELEASE);
                if (e->ticks_done) *e->ticks_done = best;
            } else {
                best = n; /* no copy of that tick (cannot happen with a publisher): end here */
            }
        }
        __atomic_store_n(&y->end_go, best, __ATOMIC_RELEASE);
        bump(&y->go_futex, &y->go_waiters);
        for (int w = 0; w < e->n_workers; w++) {
            int64_t m = __atomic_load_n(&y->w[w].end_tick, __ATOMIC_ACQUIRE);
            if (w != e->me && m > 0 && m <= best)
                if (wait_ge(e, &y->w[w].done, m, &y->done_futex, &y->done_waiters, false, -1)) break;
        }
    }
    e->fail_slave = who;
    e->fail_status = TL_ST_ENDED;
    e->fail_tick = best;
    e->fail_last_time = last;
    return true;
}

/* Coordinator with remote multi-rate slaves: keep the store of tick n after its commit
 * phase (see rewind_* in the engine). Allocated at the first call. */
static void keep_for_rewind(engine_t *e, int64_t n) {
    if (!e->sync || e->me != 0) { e->rewind_cap = -1; return; } /* one process: ends are never late */
    if (!e->pub_seq) return;
    if (!e->rewind_ticks) {
        int64_t cap = 0;
        for (int i = 0; i < e->n_slaves; i++)
            if (e->s[i].worker != e->me && e->s[i].k > cap) cap = e->s[i].k;
        if (cap < 2) { e->rewind_cap = -1; return; } /* rate-1 remote slaves cannot end past a tick */
        e->rewind_f64 = malloc((size_t)(cap * (e->n_pub_f64 > 0 ? e->n_pub_f64 : 1)) * sizeof(double));
        e->rewind_i64 = malloc((size_t)(cap * (e->n_pub_i64 > 0 ? e->n_pub_i64 : 1)) * sizeof(int64_t));
        e->rewind_ticks = malloc((size_t)cap * sizeof(int64_t));
        if (!e->rewind_f64 || !e->rewind_i64 || !e->rewind_ticks) { e->rewind_cap = -1; return; }
        for (int64_t i = 0; i < cap; i++) e->rewind_ticks[i] = -1;
        e->rewind_cap = cap;
    }
    if (e->rewind_cap <= 0) return;
    int64_t slot = n % e->rewind_cap;
    memcpy(e->rewind_f64 + slot * e->n_pub_f64, e->f64, (size_t)e->n_pub_f64 * sizeof(double));
    memcpy(e->rewind_i64 + slot * e->n_pub_i64, e->i64, (size_t)e->n_pub_i64 * sizeof(int64_t));
    e->rewind_ticks[slot] = n;
}

static void apply_profiles(engine_t *e, int64_t n);
void tl_snapshot(engine_t *e, int64_t n);

/* The last tick has no start phase: its profiles, then its snapshot. */
void tl_finish(engine_t *e, int64_t n) {
    if (e->n_prof) apply_profiles(e, n);
    tl_snapshot(e, n);
}

static inline bool due(const engine_t *e, const slave_t *s, int64_t n) {
    return (s->k == 1 || n % s->k == 0) && n + s->k <= e->n_end && !s->ended;
}

/* Wake the clients that sleep until the next publication (rtdb Database.wait_for_tick):
 * they set *pub_waiters and FUTEX_WAIT on the low 32 bits of seq. Costs one load per tick
 * while nobody waits; the flag is cleared here and set again by each waiter, which also
 * bounds its sleep, so a wake-up lost to the race between the two is a short delay. */
static inline void wake_readers(engine_t *e) {
    if (e->pub_waiters && __atomic_load_n(e->pub_waiters, __ATOMIC_SEQ_CST)) {
        __atomic_store_n(e->pub_waiters, 0, __ATOMIC_RELAXED);
        syscall(SYS_futex, (int32_t *)e->pub_seq, FUTEX_WAKE, INT32_MAX, NULL, NULL, 0);
    }
}

/* The snapshot of tick n: committed outputs of n plus the inputs fed at n. */
/* Publish tick n's store as the RTDB snapshot only (no history row, no recording). */
void tl_publish(engine_t *e, int64_t n) {
    if (e->pub_seq) {
        uint64_t seq = *e->pub_seq;
        __atomic_store_n(e->pub_seq, seq + 1, __ATOMIC_RELEASE); /* odd: being written */
        __atomic_thread_fence(__ATOMIC_SEQ_CST);
        memcpy(e->pub_f64, e->f64, (size_t)e->n_pub_f64 * sizeof(double));
        memcpy(e->pub_i64, e->i64, (size_t)e->n_pub_i64 * sizeof(int64_t));
        if (e->pub_forced_f64) memcpy(e->pub_forced_f64, e->forced_f64, (size_t)e->n_pub_f64);
        if (e->pub_forced_i64) memcpy(e->pub_forced_i64, e->forced_i64, (size_t)e->n_pub_i64);
        *e->pub_tick = n;
        *e->pub_time = e->t0 + (double)n * e->h;
        __atomic_store_n(e->pub_seq, seq + 2, __ATOMIC_RELEASE); /* even: consistent */
        if (!e->hist) wake_readers(e); /* with a history ring: after its row (tl_snapshot) */
    }
}

void tl_snapshot(engine_t *e, int64_t n) {
    tl_record(e, n);
    tl_publish(e, n);
    if (e->hist) {
        uint64_t k = *e->hist_head;
        /* a lossless consumer (the supervisor feeding recorders) registered: never
         * overwrite a row it has not taken (back-pressure policy: block, do not drop) */
        if (e->sync)
            while (e->sync->hist_consumed >= 0 && (int64_t)k - e->sync->hist_consumed >= e->hist_cap && !e->sync->stop) {
                struct timespec ts = {0, 50000};
                nanosleep(&ts, NULL);
            }
        int64_t *row = e->hist + (int64_t)(k % (uint64_t)e->hist_cap) * e->hist_words;
        int64_t nf = e->n_pub_f64 > 0 ? e->n_pub_f64 : 1; /* layout: max(1, n) words per store */
        row[0] = n;
        memcpy(row + 1, e->f64, (size_t)e->n_pub_f64 * sizeof(double));
        memcpy(row + 1 + nf, e->i64, (size_t)e->n_pub_i64 * sizeof(int64_t));
        __atomic_store_n(e->hist_head, k + 1, __ATOMIC_RELEASE);
        wake_readers(e);
    }
}

void tl_set_history(engine_t *e, int64_t *rows, int64_t cap, int64_t words, uint64_t *head) {
    e->hist = rows;
    e->hist_cap = cap;
    e->hist_words = words;
    e->hist_head = head;
}

void tl_set_publisher(engine_t *e, double *f64, int64_t *i64, int64_t n_f64, int64_t n_i64,
                      uint8_t *forced_f64, uint8_t *forced_i64, uint64_t *seq, int64_t *tick, double *time) {
    e->pub_f64 = f64;
    e->pub_i64 = i64;
    e->pub_forced_f64 = forced_f64;
    e->pub_forced_i64 = forced_i64;
    e->n_pub_f64 = n_f64;
    e->n_pub_i64 = n_i64;
    e->pub_seq = seq;
    e->pub_tick = tick;
    e->pub_time = time;
}

void tl_set_publish_waiters(engine_t *e, int32_t *waiters) { e->pub_waiters = waiters; }

void tl_set_stats(engine_t *e, tl_stats_row_t *rows, int64_t *ticks_done, int64_t *misses) {
    e->stats = rows;
    e->ticks_done = ticks_done;
    e->misses = misses;
}

static inline bool due(const engine_t *e, const slave_t *s, int64_t n);

static inline void transfers_due(engine_t *e, int from, int64_t n) {
    for (int i = from; i < e->n_slaves; i++)
        if (e->s[i].n_x && due(e, &e->s[i], n)) transfer(e, e->s[i].x, e->s[i].n_x);
}

/* Start every slave due at tick n: connection transfers into their inputs, the snapshot
 * of tick n, then set inputs, doStep and get outputs. Every transfer reads only
 * committed values and writes only inputs, and every step writes only its slave's
 * pending buffer, so neither their order nor the snapshot's place among them changes
 * any value. With other workers, all transfers and the snapshot come first, then the
 * release of tick n, then the steps; alone, each slave's transfers come right before
 * its step (one pass over the slaves) and the snapshot after the last one (also when a
 * step fails: the snapshot is the same). *clock: see start_slave. Returns 0, or the
 * failing status (fail_* say who). */
static int32_t start_tick(engine_t *e, int64_t n, int64_t start_ns) {
    if (e->n_prof) apply_profiles(e, n);
    sync_t *y = e->sync;
    int64_t clock = e->tsc_ns > 0 ? read_tsc() : start_ns; /* the step clock's chain */
    if (y) {
        transfers_due(e, 0, n);
        tl_snapshot(e, n);
        __atomic_store_n(&y->go, n, __ATOMIC_RELEASE); /* release tick n to the other workers */
        bump(&y->go_futex, &y->go_waiters);
        clock = step_clock(e);
    }
    for (int i = 0; i < e->n_slaves; i++) {
        slave_t *s = &e->s[i];
        if (!due(e, s, n)) continue;
        if (!y && s->n_x) transfer(e, s->x, s->n_x);
        if (!s->inst) continue;
        if (y) {
            y->w[e->me].cur_slave = i;
            y->w[e->me].cur_tick = n;
            y->w[e->me].step_started_ns = step_clock_to_ns(e, clock);
        }
        int st = start_slave(e, s, n, &clock);
        if (y) y->w[e->me].step_started_ns = 0;
        if (st != TL_ST_OK) {
            e->fail_slave = i;
            e->fail_status = st;
            e->fail_tick = n;
            if (!y) {
                transfers_due(e, i + 1, n);
                tl_snapshot(e, n);
            }
            return st;
        }
    }
    if (y) __atomic_store_n(&y->w[e->me].progress, n, __ATOMIC_RELEASE);
    else tl_snapshot(e, n);
    return TL_ST_OK;
}

int32_t tl_start(engine_t *e, int64_t n) {
    return start_tick(e, n, now_ns());
}

/* Run from tick n_from (whose commit phase is already done) towards n_to.
 * Returns the tick n reached: its commit phase done, its start phase not yet. It
 * returns early, at the first tick boundary, when *attention is non-zero (a client
 * wrote something), so the caller can apply writes before start(n). Returns -1 on a
 * failing or terminating step (see tl_fail). */
int64_t tl_run(engine_t *e, int64_t n_from, int64_t n_to, volatile int32_t *attention) {
    int64_t n = n_from;
    int64_t clock = now_ns(); /* the end of one tick is the start of the next */
    while (n < n_to) {
        int64_t t0 = clock;
        if (start_tick(e, n, clock) != TL_ST_OK) return TL_RUN_FAILED;
        n++;
        tl_commit(e, n);
        if (wait_remote_commits(e, n)) { take_remote_fail(e); return TL_RUN_FAILED; }
        if (e->rewind_cap >= 0) keep_for_rewind(e, n);
        clock = now_ns();
        step_clock_refine(e, clock);
        if (e->stats) stat_add(e->stats, clock - t0);
        if (e->ticks_done) *e->ticks_done = n;
        if (ended_at(e, n)) return TL_RUN_FAILED;
        if (attention && *attention) break;
        if (e->rec_cap && e->rec_count >= e->rec_cap) break;
    }
    return n;
}

/* Real-time pacing: tick n is released at wall_ns0 + (n - n0) * period_ns on the
 * monotonic clock (absolute deadlines: lateness never accumulates into drift) and
 * must complete before the next release. Turnaround = completion - release. A miss
 * is counted (and, with stop_on_overrun, ends the call with -2). Returns like tl_run. */
int64_t tl_run_rt(engine_t *e, int64_t n_from, int64_t n_to, volatile int32_t *attention, int64_t wall_ns0,
                  int64_t n0, int64_t period_ns, int32_t stop_on_overrun, int64_t spin_ns) {
    int64_t n = n_from;
    /* the default timer slack (50 us) would delay every wake-up by that much */
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    if (e->sync) {
        e->sync->rt_wall0 = wall_ns0;
        e->sync->rt_n0 = n0;
        e->sync->rt_spin = spin_ns + RT_SPIN_LEAD_NS; /* the others wake a little earlier than the coordinator */
        __atomic_store_n(&e->sync->rt_period, period_ns, __ATOMIC_RELEASE);
    }
    /* spin_ns >= the period: --busy-wait (never sleeps); else the initial margin */
    bool busy = spin_ns >= period_ns;
    if (!busy && (e->adapt.period != period_ns)) spin_adapt_reset(&e->adapt, period_ns, spin_ns);
    while (n < n_to) {
        int64_t release = wall_ns0 + (n - n0) * period_ns;
        /* sleep until shortly before the release, then spin the rest: wake-up latency on
         * a virtual machine is tens of microseconds, which a sleep alone would add to
         * every turnaround. The margin adapts to the wake-ups measured (spin_adapt.h). */
        if (!busy) spin_sleep_before(&e->adapt, release, 0);
        int64_t clock;
        while ((clock = now_ns()) < release) {}
        if (start_tick(e, n, clock) != TL_ST_OK) return TL_RUN_FAILED;
        n++;
        tl_commit(e, n);
        if (wait_remote_commits(e, n)) { take_remote_fail(e); return TL_RUN_FAILED; }
        if (e->rewind_cap >= 0) keep_for_rewind(e, n);
        int64_t done = now_ns();
        step_clock_refine(e, done);
        int64_t turnaround = done - release;
        bool missed = done > release + period_ns;
        if (e->stats) {
            stat_add(e->stats, turnaround);
            if (missed) e->stats[0].misses++;
            e->stats[0].spin_margin = busy ? period_ns : e->adapt.margin;
        }
        if (missed && e->misses) (*e->misses)++;
        if (missed) {
            if (e->n_miss < TL_MISS_RING) {
                e->miss_tick[e->n_miss] = n; /* tick n was reached late (like ticks_done) */
                e->miss_turnaround[e->n_miss++] = turnaround;
            } else {
                e->miss_untold++;
            }
        }
        if (e->ticks_done) *e->ticks_done = n;
        if (ended_at(e, n)) return TL_RUN_FAILED;
        if (missed && stop_on_overrun) return TL_RUN_OVERRUN - n;
        if (attention && *attention) break;
        if (e->rec_cap && e->rec_count >= e->rec_cap) break;
    }
    return n;
}

int32_t tl_take_misses(engine_t *e, int64_t *ticks, int64_t *turnaround_ns, int32_t cap, int64_t *untold) {
    int32_t n = e->n_miss < cap ? e->n_miss : cap;
    memcpy(ticks, e->miss_tick, (size_t)n * sizeof *ticks);
    memcpy(turnaround_ns, e->miss_turnaround, (size_t)n * sizeof *turnaround_ns);
    *untold = e->miss_untold + (e->n_miss - n);
    e->n_miss = 0;
    e->miss_untold = 0;
    return n;
}

void tl_fail(const engine_t *e, int32_t *slave, int32_t *status, int64_t *tick, double *last_time) {
    *slave = e->fail_slave;
    *status = e->fail_status;
    *tick = e->fail_tick;
    *last_time = e->fail_last_time;
}

void tl_clear_fail(engine_t *e) { e->fail_slave = -1; e->fail_status = 0; }

/* Per-slave step cost: steps, last, max and total in nanoseconds. */
void tl_slave_stats(const engine_t *e, int32_t idx, int64_t *out4) {
    const slave_t *s = &e->s[idx];
    if (e->stats) {
        const tl_stats_row_t *row = &e->stats[1 + idx];
        out4[0] = row->count;
        out4[1] = row->last;
        out4[2] = row->max;
        out4[3] = row->sum;
        return;
    }
    out4[0] = s->steps;
    out4[1] = s->cost_last_ns;
    out4[2] = s->cost_max_ns;
    out4[3] = s->cost_total_ns;
}

/* ---- a worker other than the coordinator ------------------------------------------ */
static bool any_local(const engine_t *e, int64_t n, bool commits) {
    for (int i = 0; i < e->n_slaves; i++) {
        const slave_t *s = &e->s[i];
        if (!s->inst) continue;
        if (commits ? s->commit_tick == n : due(e, s, n)) return true;
    }
    return false;
}

/* Run this worker's slaves from tick n_from to n_to (see the hand-off comment above).
 * Returns the last tick reached, or -1 after a failing/terminating step (reported in
 * the sync block for the coordinator) or a stop. */
int64_t tl_worker_run(engine_t *e, int64_t n_from, int64_t n_to) {
    sync_t *y = e->sync;
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    wslot_t *me = &y->w[e->me];
    for (int64_t n = n_from; n <= n_to; n++) {
        if (any_local(e, n, true)) {
            /* the tick a slave of ours ended at: committed once the coordinator says so
             * (end_go), having put the store back to that tick if it had gone past it */
            bool at_end = e->end_tick > 0 && n == e->end_tick;
            if (wait_ge(e, at_end ? &y->end_go : &y->go, at_end ? n : n - 1, &y->go_futex, &y->go_waiters, false, -1))
                return TL_RUN_FAILED;
            tl_commit(e, n);
            __atomic_store_n(&me->done, n, __ATOMIC_RELEASE);
            bump(&y->done_futex, &y->done_waiters);
            if (e->end_tick > 0 && n >= e->end_tick) { /* the coordinator ends the run here */
                __atomic_store_n(&me->progress, n, __ATOMIC_RELEASE);
                return n;
            }
        }
        if (n == n_to || !any_local(e, n, false)) {
            /* after an end, rows past the last step may yet be rewound: no progress */
            if (e->end_tick <= 0) __atomic_store_n(&me->progress, n, __ATOMIC_RELEASE);
            continue;
        }
        /* paced: sleep until rt_spin before the release, then (with a spin at all, i.e. on
         * a core of our own) spin through the release to spin_ns past it. The coordinator
         * releases tick n a little after the release time (its transfers and snapshot
         * first); a spin that ended before that fell back to the futex, and every tick
         * then paid a wake-up (tens of us on a VM) on the critical path (measured with
         * benchmarks/realtime.py: +2.7 us median over the tick cost). */
        int64_t spin_through = 0;
        if (y->rt_period > 0 && __atomic_load_n(&y->go, __ATOMIC_ACQUIRE) < n) {
            int64_t period = y->rt_period, release = y->rt_wall0 + (n - y->rt_n0) * period;
            /* rt_spin: the coordinator's initial margin + 20 us (the others wake a little
             * earlier than it); a busy-waiting coordinator's is the period or more */
            int64_t early = y->rt_spin - RT_SPIN_LEAD_NS;
            if (early >= period) {
                sleep_until(release - y->rt_spin);
            } else {
                if (e->adapt.period != period) spin_adapt_reset(&e->adapt, period, early);
                spin_sleep_before(&e->adapt, release, RT_SPIN_LEAD_NS);
            }
            if (e->spin_ns > 0) spin_through = release + e->spin_ns;
        }
        /* worker 0 releases: its steps time the sleep */
        if (wait_ge_spin(e, &y->go, n, &y->go_futex, &y->go_waiters, false, 0, spin_through)) return TL_RUN_FAILED;
        if ((n & 1023) == 0) step_clock_refine(e, now_ns()); /* no monotonic read per tick here */
        int64_t clock = step_clock(e);
        for (int i = 0; i < e->n_slaves; i++) {
            slave_t *s = &e->s[i];
            if (!s->inst || !due(e, s, n)) continue;
            me->cur_slave = i;
            me->cur_tick = n;
            me->step_started_ns = step_clock_to_ns(e, clock);
            int st = start_slave(e, s, n, &clock);
            me->step_started_ns = 0;
            if (st != TL_ST_OK) {
                me->fail_slave = i;
                me->fail_status = st;
                me->fail_tick = n;
                me->fail_last_time = e->fail_last_time;
                int32_t state = st == TL_ST_TERMINATED ? TL_WORKER_TERMINATED : TL_WORKER_FAILED;
                __atomic_store_n(&me->state, state, __ATOMIC_RELEASE);
                bump(&y->done_futex, &y->done_waiters);
                return TL_RUN_FAILED;
            }
            if (s->ended && me->end_tick <= 0) { /* tell the coordinator before done reaches it */
                me->fail_slave = e->end_slave;
                me->fail_status = TL_ST_ENDED;
                me->fail_tick = e->end_tick;
                me->fail_last_time = e->end_last_time;
                __atomic_store_n(&me->end_tick, e->end_tick, __ATOMIC_RELEASE);
                bump(&y->done_futex, &y->done_waiters); /* a coordinator waiting for our commit learns of it */
            }
        }
        if (e->end_tick <= 0) __atomic_store_n(&me->progress, n, __ATOMIC_RELEASE);
    }
    return n_to;
}

/* Coordinator or supervisor: make every worker return. */
void tl_sync_stop(sync_t *y) {
    y->stop = 1;
    bump(&y->go_futex, &y->go_waiters);
    bump(&y->done_futex, &y->done_waiters);
}

/* ---- real-time preparation (tickloop.h) --------------------------------------------- */
static __attribute__((noinline)) void prefault_stack(int64_t bytes) {
    volatile char *buf = __builtin_alloca((size_t)bytes);
    for (int64_t i = 0; i < bytes; i += 4096) buf[i] = 0; /* one write per page */
}

int32_t tl_rt_prepare(int64_t stack_bytes, int32_t lock_memory) {
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0); /* the default 50 us would delay every wake-up */
    if (stack_bytes > 0) prefault_stack(stack_bytes);
    if (lock_memory && mlockall(MCL_CURRENT) != 0) return errno;
    return 0;
}

static int cmp_i64(const void *a, const void *b) {
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

int32_t tl_wakeup_percentiles(int32_t samples, int64_t sleep_ns, const int32_t *permilles, int32_t n, int64_t *out) {
    if (samples < 1 || samples > 100000 || n < 1) return -1;
    int64_t *late = malloc((size_t)samples * sizeof *late);
    if (!late) return -1;
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    for (int32_t i = 0; i < samples; i++) {
        int64_t target = now_ns() + sleep_ns;
        sleep_until(target);
        late[i] = now_ns() - target;
    }
    qsort(late, (size_t)samples, sizeof *late, cmp_i64);
    for (int32_t j = 0; j < n; j++) {
        int64_t q = (int64_t)samples * permilles[j] / 1000;
        out[j] = late[q < samples ? q : samples - 1];
    }
    free(late);
    return 0;
}

int64_t tl_wakeup_latency_ns(int32_t samples, int64_t sleep_ns, int32_t permille) {
    int64_t v = -1;
    if (samples > 10000 || tl_wakeup_percentiles(samples, sleep_ns, &permille, 1, &v) != 0) return -1;
    return v;
}
