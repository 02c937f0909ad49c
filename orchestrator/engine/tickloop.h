/* The C interface of rtcosim's compiled tick loop (tickloop.c): the one source of truth.
 *
 * Every constant, shared struct and function that Python uses is declared here and
 * nowhere else. The Python side does not restate any of it:
 *   - orchestrator/_build_native.py hands this file to cffi's cdef, so the compiled
 *     module orchestrator._tickloop (built at install time, see setup.py) carries the
 *     constants, the struct layouts (as the C compiler laid them out) and the functions;
 *   - orchestrator/native.py reads the integer #defines of this file for the Python
 *     constants (WIRE_*, X_*, ...), and orchestrator/engine/loop.py checks at load that
 *     the compiled module was built from this very file and that the numpy dtypes of the
 *     shared structs (the sync block, rtdb's STATS_ROW) match the compiled layout.
 *
 * Rules that keep this file readable by cffi's cdef: constants are `#define TL_NAME
 * <integer>` (nothing else on the line), structs are plain (no bit fields, no
 * attributes, no bool), functions take and return only the types declared here or
 * fixed-width integers, double, char and void pointers. Other preprocessor lines (the
 * guard, the includes) are dropped by the builder.
 */
#ifndef RTCOSIM_TICKLOOP_H
#define RTCOSIM_TICKLOOP_H

#include <stdint.h>

/* Bump when a struct, a constant's meaning or a signature changes incompatibly. */
#define TL_ABI_VERSION 4

/* ---- wire types: how a value crosses the FMI C API (fmi/description.py) ------------ */
#define TL_WIRE_F64 0
#define TL_WIRE_F32 1
#define TL_WIRE_I8 2
#define TL_WIRE_U8 3
#define TL_WIRE_I16 4
#define TL_WIRE_U16 5
#define TL_WIRE_I32 6
#define TL_WIRE_U32 7
#define TL_WIRE_I64 8
#define TL_WIRE_U64 9
#define TL_WIRE_BOOL 10  /* FMI 3 C bool */
#define TL_WIRE_BOOL2 11 /* FMI 2 fmi2Boolean (int) */
#define TL_WIRE_STR 12
#define TL_WIRE_COUNT 13

/* A String value lives in TL_STR_WORDS consecutive int64 words of the i64 store (from
 * its slot on): its UTF-8 bytes, NUL-terminated, so at most 8 * TL_STR_WORDS - 1 bytes
 * (rtdb/codec.py STR_WORDS; checked at load). The slot's forced flag is its first word's. */
#define TL_STR_WORDS 32

/* ---- connection transfer kinds (plan.py) -------------------------------------------- */
#define TL_X_LIN_F64 0    /* f64 -> f64, dst = src * factor + offset */
#define TL_X_COPY_I64 1   /* i64 -> i64 */
#define TL_X_I64_TO_F64 2 /* i64 -> f64, linear */
#define TL_X_MAP_I64 3    /* i64 -> i64 through a (from, to) table (tl_set_maps) */
#define TL_X_LIN_I64 4    /* i64 -> i64, linear, rounded half away from zero */
#define TL_X_COPY_STR 5   /* String words -> String words (TL_STR_WORDS from src, dst) */

/* ---- step status (FMI status values, plus the loop's own) -------------------------- */
#define TL_ST_OK 0
#define TL_ST_WARNING 1
#define TL_ST_DISCARD 2
#define TL_ST_ERROR 3
#define TL_ST_FATAL 4
#define TL_ST_TERMINATED 100 /* the FMU asked to end the simulation; its step is dropped */
/* TL_ST_ENDED: the FMU asked to end the simulation after completing its step; fail_tick
 * is the tick it reached, committed, its snapshot not yet taken */
#define TL_ST_ENDED 101
/* TL_ST_STR_TOO_LONG: a String output is longer than 8 * TL_STR_WORDS - 1 bytes */
#define TL_ST_STR_TOO_LONG 102

/* ---- return codes of the set-up functions (0 on success) ---------------------------- */
#define TL_OK 0
#define TL_EARG -1      /* an index, rate, wire or count out of range */
#define TL_ENOADAPTER -2 /* no adapter for this wire type in this FMI version */
#define TL_ENOMEM -3

/* tl_run / tl_run_rt / tl_worker_run: a tick >= 0, or */
#define TL_RUN_FAILED -1  /* a step failed or terminated (tl_fail says who), or a stop */
#define TL_RUN_OVERRUN -2 /* tl_run_rt with stop_on_overrun: returns TL_RUN_OVERRUN - tick */

/* batch directions (tl_add_batch) and transfer phases (tl_add_xfer) */
#define TL_DIR_INPUT 0  /* set before the step */
#define TL_DIR_OUTPUT 1 /* got after the step */
#define TL_PHASE_INPUTS 0     /* before the slave's step: its inputs */
#define TL_PHASE_POST_COMMIT 1 /* right after its commit (system outputs) */

/* input profile modes (tl_add_profile), or-ed */
#define TL_PROFILE_LINEAR 0
#define TL_PROFILE_HOLD 1
#define TL_PROFILE_FORCE 2 /* also over the slot's forced flag (a replay in place of the source) */

/* ---- the multi-worker hand-off block (one MAP_SHARED mapping, tl_sync_*) ----------- */
#define TL_MAX_WORKERS 64

/* tl_wslot_t.state */
#define TL_WORKER_RUNNING 0
#define TL_WORKER_FAILED 1
#define TL_WORKER_TERMINATED 2
#define TL_WORKER_EXITED 3

/* One worker's slot. */
typedef struct {
    int64_t done;            /* last tick whose commits this worker has made */
    int64_t step_started_ns; /* monotonic time the current FMI call began; 0: none */
    int32_t state;           /* TL_WORKER_* */
    int32_t cur_slave;       /* slave in the current FMI call (for crash reports) */
    int32_t fail_slave;
    int32_t fail_status;
    int64_t fail_tick;
    int64_t cur_tick;
    double fail_last_time;
    int64_t progress; /* every step this worker started at a tick <= progress has returned OK */
    int64_t end_tick; /* > 0: a slave of this worker ended the simulation at this tick, having
                       * completed its step to it (fail_slave says which); written before
                       * done reaches it */
} tl_wslot_t;

typedef struct {
    volatile int64_t go; /* last tick released by the coordinator */
    volatile int32_t go_futex;
    volatile int32_t go_waiters;
    int64_t pad0[6];
    volatile int64_t stop; /* non-zero: every worker returns */
    int64_t pad1[7];
    volatile int32_t done_futex;
    volatile int32_t done_waiters;
    int64_t pad2[7];
    volatile int64_t hist_consumed; /* rows a lossless consumer has taken; -1: none */
    /* real-time pacing, so the other workers can wake just before each release
     * instead of paying a futex wake-up (tens of us on a VM) on every tick */
    volatile int64_t rt_wall0;
    volatile int64_t rt_n0;
    volatile int64_t rt_period;
    volatile int64_t rt_spin;
    /* a worker whose slave ended the simulation at end_tick commits that tick only once
     * the coordinator has set end_go to it (after rewinding the store if it ran past) */
    volatile int64_t end_go;
    int64_t pad3[2];
    tl_wslot_t w[TL_MAX_WORKERS];
} tl_sync_t;

/* ---- statistics: one row per measured duration (rtdb/layout.py STATS_ROW) ----------
 * row 0 the tick turnaround, row 1 + i slave i's step cost. Bin b of the histogram
 * counts durations whose top bits give 16 * msb + the next 4 bits (3-6 % wide, so that
 * a median of 20 us is known within 1 us before interpolation; durations from 2^41 ns,
 * about 37 minutes, share the last bin). */
#define TL_HIST_SUB_BITS 4
#define TL_HIST_BINS 656

typedef struct {
    int64_t count;
    int64_t last;
    int64_t min;
    int64_t max;
    int64_t sum; /* ns */
    int64_t misses;
    int64_t spin_margin; /* row 0 of a paced run: the spin margin its loop uses now (ns) */
    int64_t pad;
    int64_t hist[TL_HIST_BINS];
} tl_stats_row_t;

/* ---- the engine ---------------------------------------------------------------------- */
typedef struct tl_engine tl_engine_t;

/* Construction. The store arrays (f64, i64, forced flags) belong to the caller and must
 * outlive the engine; everything else passed in is copied. */
tl_engine_t *tl_create(double t0, double h, int64_t n_end, double *f64, int64_t *i64, uint8_t *forced_f64,
                       uint8_t *forced_i64, int32_t n_slaves);
void tl_destroy(tl_engine_t *e);
void tl_set_end(tl_engine_t *e, int64_t n_end);
/* fn_*: FMI function pointers; version 2 or 3 selects the adapters once */
int32_t tl_set_slave(tl_engine_t *e, int32_t idx, void *inst, int64_t k, int32_t version, void *fn_step,
                     void *fn_bstat, void *fn_rstat);
int32_t tl_set_remote_slave(tl_engine_t *e, int32_t idx, int64_t k, int32_t worker);
int32_t tl_add_batch(tl_engine_t *e, int32_t idx, int32_t dir, int32_t version, int32_t wire, void *fn, int64_t n,
                     const uint32_t *vrs, const int64_t *slots);
int32_t tl_add_xfer(tl_engine_t *e, int32_t idx, int32_t phase, int32_t kind, int64_t src, int64_t dst,
                    double factor, double offset, int64_t map_off, int64_t map_n);
int32_t tl_set_maps(tl_engine_t *e, const int64_t *pairs, int64_t n_pairs);
int32_t tl_add_profile(tl_engine_t *e, int32_t is_f64, int64_t slot, int32_t mode, int64_t n, const double *pos,
                       const double *val);

/* Observers: the recorder buffer, the RTDB snapshot (seqlock: *seq odd while the
 * values, the forced flags, *tick and *time are written), its history ring, statistics. */
void tl_set_recorder(tl_engine_t *e, double *rec_f64, int64_t *rec_i64, int64_t *rec_ticks, int64_t cap,
                     int64_t every, int64_t n_f64, int64_t n_i64);
int64_t tl_rec_take(tl_engine_t *e);
void tl_set_publisher(tl_engine_t *e, double *f64, int64_t *i64, int64_t n_f64, int64_t n_i64,
                      uint8_t *forced_f64, uint8_t *forced_i64, uint64_t *seq, int64_t *tick, double *time);
void tl_set_history(tl_engine_t *e, int64_t *rows, int64_t cap, int64_t words, uint64_t *head);
/* The RTDB's seq_waiters word: set by a client that sleeps on the futex of seq's low 32 bits
 * until the next publication; the loop wakes it after the snapshot (and history row). */
void tl_set_publish_waiters(tl_engine_t *e, int32_t *waiters);
void tl_set_stats(tl_engine_t *e, tl_stats_row_t *rows, int64_t *ticks_done, int64_t *misses);

/* The tick boundary (see tickloop.c) and the runs. */
void tl_commit(tl_engine_t *e, int64_t n);
int32_t tl_start(tl_engine_t *e, int64_t n);
void tl_record(tl_engine_t *e, int64_t n);
void tl_publish(tl_engine_t *e, int64_t n);
void tl_snapshot(tl_engine_t *e, int64_t n);
void tl_finish(tl_engine_t *e, int64_t n);
int64_t tl_run(tl_engine_t *e, int64_t n_from, int64_t n_to, volatile int32_t *attention);
int64_t tl_run_rt(tl_engine_t *e, int64_t n_from, int64_t n_to, volatile int32_t *attention, int64_t wall_ns0,
                  int64_t n0, int64_t period_ns, int32_t stop_on_overrun, int64_t spin_ns);
/* The deadline misses of tl_run_rt since the last call: up to `cap` of them (tick and
 * turnaround, ns) into the arrays, oldest first; *untold = how many more there were (the
 * loop keeps TL_MISS_RING between calls, the rest it only counts). Returns how many. */
#define TL_MISS_RING 256
int32_t tl_take_misses(tl_engine_t *e, int64_t *ticks, int64_t *turnaround_ns, int32_t cap, int64_t *untold);
void tl_fail(const tl_engine_t *e, int32_t *slave, int32_t *status, int64_t *tick, double *last_time);
void tl_clear_fail(tl_engine_t *e);
/* steps, last, max and total cost in ns */
void tl_slave_stats(const tl_engine_t *e, int32_t idx, int64_t *out4);

/* Real-time preparation of the calling process: timer slack 1 ns, the stack pre-faulted
 * (stack_bytes), and with lock_memory every current mapping locked and pre-faulted
 * (mlockall MCL_CURRENT). Returns 0, or the errno of mlockall (the rest is done anyway). */
int32_t tl_rt_prepare(int64_t stack_bytes, int32_t lock_memory);
/* The wake-up latency of this process: the given permille (e.g. 900) of `samples`
 * overshoots of an absolute clock_nanosleep of sleep_ns, in ns. */
int64_t tl_wakeup_latency_ns(int32_t samples, int64_t sleep_ns, int32_t permille);
/* The same, several percentiles of one series: out[j] = the permilles[j]-th overshoot;
 * 0, or -1 (bad arguments, no memory). */
int32_t tl_wakeup_percentiles(int32_t samples, int64_t sleep_ns, const int32_t *permilles, int32_t n, int64_t *out);

/* Multi-worker runs. */
int64_t tl_sync_size(void);
void tl_sync_init(tl_sync_t *y);
void tl_sync_stop(tl_sync_t *y);
void tl_set_sync(tl_engine_t *e, tl_sync_t *y, int32_t me, int32_t n_workers, int64_t spin_ns);
int64_t tl_worker_run(tl_engine_t *e, int64_t n_from, int64_t n_to);

#endif
