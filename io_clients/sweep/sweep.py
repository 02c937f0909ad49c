"""A sweep: the variants of a design, run on Dask, their metrics in one table.

    from io_clients.sweep import Sweep, linspace

    sweep = Sweep("ssp_configs/vehicle.ssp", params={"chassis.m_sprung": linspace(1200, 1800, 7)},
                  metrics={"v_end": "final(vx)", "t100": "time_above(vx, 27.78)"},
                  scenario="ssp_configs/scenarios/full_throttle_acceleration.json")
    table = sweep.run()                        # a LocalCluster, one worker process per core
    table = sweep.run(workers=4)               # or 4 processes; workers=0: here, one after another
    table = sweep.run(scheduler="tcp://host:8786")   # a running Dask scheduler (a cluster)
    sweep.run(out="results.parquet")           # .parquet or .csv, written atomically

Call order: ``Sweep(...)`` checks everything that can be checked before any run (the
design, the metrics, every parameter name against the system, the output's extension)
and raises ConfigError/ValidationError in one line each; ``run()`` runs every variant and
returns the table (a pandas DataFrame, one row per variant in design order: 'variant',
each parameter, each metric, 'status' ('ok', 'failed', 'crashed'), 'message',
'seconds' (the run's wall time), 'cpu_seconds' (its CPU time), 'load_seconds' (the load,
paid by a worker's first variant),
'worker').

Tasks: one per variant, ``runner.run_variant``; each Dask worker process keeps its
loaded system (``Runner``) between variants. Back-pressure: no more tasks are handed to
the scheduler than the cluster has worker threads, the next as each ends, so a worker
holds only the variant it runs. A variant whose FMU fails is a 'failed' row with the
error's message. One whose FMU kills the worker process (a segmentation fault, an
abort) is run once more on a fresh worker (the nanny starts one) and, when that dies too,
is a 'crashed' row; the sweep goes on. With ``run(variant_timeout=S)`` a variant whose
run lasts longer than S s (an FMU step that never returns) is a 'failed' row "timed out
after S s": its task is cancelled and its worker process ended (the nanny starts a fresh
one, which loads the system again). On our LocalCluster the scheduler itself retries
no task whose worker died (``allowed-failures`` 0); on a cluster of your own that is the
scheduler's setting (Dask's default retries such a task on 3 more workers first).
"""
from __future__ import annotations

import io
import math
import os
import sys
import time

from orchestrator.api import ConfigError, check_target, write_atomic
from io_clients.sweep import design
from io_clients.sweep.metrics import parse_metric
from io_clients.sweep.runner import RunSpec, Runner, active_runs, exit_soon, run_variant

__all__ = ["Sweep", "write_table", "check_variant_timeout", "OUTPUT_FORMATS", "WORKER_PRELOAD"]

OUTPUT_FORMATS = (".parquet", ".csv")
_CRASH = ("the worker process died while running this variant (the FMU crashed the process: a segmentation "
          "fault, an abort or the memory limit), twice, on two workers; the sweep went on")


class Sweep:
    """See the module docstring. ``params``: name -> tuple/list of values (a list or a grid:
    ``linspace``), one value (held), or ``span(lo, hi)`` with ``lhs``; or a list of
    ``design.ParamSpec`` (what ``--param`` parses to). ``variants``: an explicit list of
    parameter dicts instead of a design."""

    def __init__(self, system, *, metrics: dict, params: dict | list | None = None, variants: list | None = None,
                 scenario=None, stop_time: float | None = None, step: float | None = None, lhs: int | None = None,
                 seed: int | None = None, out=None):
        if not metrics:
            raise ConfigError("sweep: give at least one metric, e.g. --metric v_end=final(chassis.vx)")
        for name, text in metrics.items():
            if not str(name).isidentifier():
                raise ConfigError(f"metric {name}={text}: NAME must be a plain identifier (letters, digits, _)")
            parse_metric(str(name), str(text))  # one-line errors before anything loads
        self.out = None
        if out is not None:
            ext = os.path.splitext(str(out))[1].lower()
            if ext not in OUTPUT_FORMATS:
                raise ConfigError(f"--out {out}: give a .parquet or .csv file (the format follows the extension)")
            check_target(out, "--out")
            self.out = str(out)
        if variants is not None:
            if params:
                raise ConfigError("sweep: give params (a design) or variants (a list), not both")
            self.variants = [dict(v) for v in variants]
        else:
            specs = params if isinstance(params, list) else design.from_mapping(dict(params or {}))
            if lhs is not None:
                self.variants = design.latin_hypercube(specs, int(lhs), seed)
            else:
                self.variants = design.grid(specs)
        if not self.variants:
            raise ConfigError("sweep: the design has no variant")
        self.param_names = list(dict.fromkeys(k for v in self.variants for k in v))
        self.spec = RunSpec.make(system, metrics=metrics, scenario=scenario, stop_time=stop_time, step=step)
        self.elapsed = None
        # the system, the scenario, the metrics' signals and every parameter name, checked here once
        with Runner(self.spec) as runner:
            runner.check_params(self.variants[0])
            self.load_seconds = runner.load_seconds

    def __len__(self) -> int:
        return len(self.variants)

    def run(self, *, workers: int | None = None, scheduler: str | None = None, client=None, progress: bool | None = None,
            out=None, variant_timeout: float | None = None):
        """Run every variant; returns the table. ``workers``: processes of a LocalCluster
        (default: one per core; 0: in this process, no Dask); ``scheduler``: the address of
        a running scheduler instead; ``client``: a ``distributed.Client`` of your own.
        ``progress``: a bar with rate and ETA on stderr (default: when stderr is a terminal).
        ``variant_timeout``: seconds of wall time a variant's run may last (counted from its
        start on its worker, the system already loaded there); one that lasts longer is a
        'failed' row ("timed out after S s"), its worker process is ended and restarted, and
        the sweep goes on. Needs Dask workers (a hung FMU cannot be stopped in this process)."""
        out = self.out if out is None else out
        if out is not None:
            Sweep._check_out(out)
        if workers is not None and workers < 0:
            raise ConfigError(f"--workers {workers}: give 0 (in this process) or a number of worker processes")
        if scheduler is not None and workers:
            raise ConfigError("--scheduler and --workers: a running scheduler has its own workers; give one of them")
        variant_timeout = check_variant_timeout(variant_timeout)
        if variant_timeout is not None and workers == 0 and scheduler is None and client is None:
            raise ConfigError(f"--variant-timeout {variant_timeout:g} needs Dask workers: a hung FMU cannot be "
                              "stopped inside this process; leave --workers 0 out (or give --workers N)")
        t0 = time.perf_counter()
        rows = self._run_rows(workers, scheduler, client, progress, variant_timeout)
        self.elapsed = time.perf_counter() - t0
        table = self._table(rows)
        if out is not None:
            write_table(table, out)
        return table

    @staticmethod
    def _check_out(out):
        if os.path.splitext(str(out))[1].lower() not in OUTPUT_FORMATS:
            raise ConfigError(f"--out {out}: give a .parquet or .csv file (the format follows the extension)")
        check_target(out, "--out")

    def _bar(self, progress):
        from tqdm import tqdm

        return tqdm(total=len(self.variants), unit="run", desc="sweep", file=sys.stderr, dynamic_ncols=True,
                    disable=(None if progress is None else not progress), smoothing=0.1)

    def _run_rows(self, workers, scheduler, client, progress, variant_timeout=None) -> list[dict]:
        if workers == 0 and scheduler is None and client is None:
            from io_clients.sweep import runner as worker_side

            rows = []
            with Runner(self.spec) as runner, self._bar(progress) as bar:
                worker_side._RUNNERS[self.spec] = runner  # this process is the one worker: loaded once
                try:
                    for i, params in enumerate(self.variants):
                        rows.append(run_variant(self.spec, i, params))
                        bar.update(1)
                finally:
                    worker_side._RUNNERS.pop(self.spec, None)
            rows[0]["load_seconds"] = runner.load_seconds
            return rows
        if client is not None:
            return self._on(client, progress, variant_timeout)
        import dask
        from distributed import Client, LocalCluster

        if scheduler is not None:
            try:
                with Client(scheduler, timeout="10s") as c:
                    return self._on(c, progress, variant_timeout)
            except OSError as exc:
                raise ConfigError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc}); start "
                                  "one with `dask scheduler` or leave --scheduler out for a local cluster") from None
        n = workers or len(os.sched_getaffinity(0))
        with dask.config.set(_LOCAL_CONFIG):
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                              silence_logs=50, preload=list(WORKER_PRELOAD)) as cluster, Client(cluster) as c:
                return self._on(c, progress, variant_timeout)

    def _on(self, client, progress, variant_timeout=None) -> list[dict]:
        """Back-pressure: at most one task per worker thread is handed to the scheduler at a
        time (a new one as each ends), so a worker holds only the variant it runs and a
        crash charges no other. A variant whose worker died runs once more on a fresh
        worker (the death may have had another cause); dying twice, it is 'crashed'.
        ``variant_timeout``: every ``_WATCH_S`` the workers say how long their runs have
        lasted (``runner.active_runs``); a run past the limit is 'failed' ("timed out after
        S s"), its task cancelled (no scheduler retries it) and its worker process ended
        (``runner.exit_soon``: the thread in the hung FMU cannot be stopped otherwise); the
        nanny starts a fresh worker, which loads the system again."""
        import uuid

        from distributed import KilledWorker, wait

        token = uuid.uuid4().hex[:12]
        # one task running per worker thread and one more waiting on the scheduler for each: the
        # scheduler hands a worker its next variant the moment it sends a result, without the
        # round trip through this client (which idled every worker for it: ~20 ms per variant
        # on a loaded machine). Our LocalCluster's worker-saturation 1.0 keeps the spare on the
        # scheduler, not on a worker, so a worker that dies takes only the variant it ran.
        window = 2 * max(1, sum(client.nthreads().values()))
        todo = list(range(len(self.variants)))[::-1]
        attempts: dict[int, int] = {}
        futures = {}  # future -> variant index
        tags = {}  # tag -> future, of the tasks in flight

        def submit(i):
            attempts[i] = attempts.get(i, 0) + 1
            key = f"rtcosim-variant-{token}-{i}-{attempts[i]}"
            future = client.submit(run_variant, self.spec, i, self.variants[i], key, pure=False, key=key)
            futures[future] = i
            tags[key] = future

        def finish(future):
            i = futures.pop(future)
            tags.pop(future.key, None)
            try:
                rows.append(future.result())
            except KilledWorker:
                if attempts[i] < 2:
                    submit(i)
                    return
                rows.append({"variant": i, "status": "crashed", "message": _CRASH})
            except Exception as exc:  # noqa: BLE001 - a task that could not run (e.g. not importable there)
                rows.append({"variant": i, "status": "failed",
                             "message": f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else ''}"})
            finally:
                future.release()
            bar.update(1)

        def reap_hung():
            """Fail every run past the limit; end the processes that hold them."""
            try:
                lasting = client.run(active_runs)
            except Exception:  # noqa: BLE001 - a worker going away meanwhile: look again next time
                return
            for worker, runs in lasting.items():
                hung = [t for t, seconds in runs.items() if seconds > variant_timeout and t in tags]
                if not hung:
                    continue
                for tag in hung:
                    future = tags.pop(tag)
                    i = futures.pop(future)
                    future.cancel()  # first: a scheduler that retries lost tasks must not run it again
                    rows.append({"variant": i, "status": "failed", "worker": -1,
                                 "message": f"timed out after {variant_timeout:g} s (its worker process was "
                                            "ended and restarted)"})
                    bar.update(1)
                try:
                    client.run(exit_soon, workers=[worker])
                except Exception:  # noqa: BLE001 - already gone
                    pass

        for _ in range(min(window, len(todo))):
            submit(todo.pop())
        rows = []
        poll = None if variant_timeout is None else min(_WATCH_S, variant_timeout / 4)
        with self._bar(progress) as bar:
            while futures:
                try:
                    wait(list(futures), timeout=poll, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    pass
                for future in [f for f in futures if f.done()]:
                    finish(future)
                if variant_timeout is not None:
                    reap_hung()
                while todo and len(futures) < window:
                    submit(todo.pop())
        return rows

    def _table(self, rows):
        import pandas as pd

        by_index = {r["variant"]: r for r in rows}
        metric_names = [n for n, _ in self.spec.metrics]
        records = []
        for i, params in enumerate(self.variants):
            r = by_index.get(i, {"status": "failed", "message": "no result came back"})
            rec = {"variant": i}
            rec.update({p: params.get(p) for p in self.param_names})
            rec.update({m: r.get(m, math.nan) for m in metric_names})
            rec.update(status=r["status"], message=r.get("message", ""), seconds=r.get("seconds", math.nan),
                       cpu_seconds=r.get("cpu_seconds", math.nan),
                       load_seconds=r.get("load_seconds", math.nan), worker=r.get("worker", -1))
            records.append(rec)
        table = pd.DataFrame.from_records(records)
        for p in self.param_names:  # one type per column (Parquet needs it): text where the values are mixed
            col = table[p]
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in col):
                table[p] = col.map(lambda v: "" if v is None else str(v))
        return table


# imported by each worker process as it starts (distributed's preload), in parallel with the
# others and with the cluster's start, so no worker's first variant pays for it (0.4 s here)
WORKER_PRELOAD = ("io_clients.sweep.runner",)

_WATCH_S = 0.25  # how often the workers are asked how long their runs have lasted (with a variant timeout)

_LOCAL_CONFIG = {
    "distributed.scheduler.allowed-failures": 0,   # a variant that kills its worker is reported, not retried
    "distributed.scheduler.worker-saturation": 1.0,  # a worker holds only the task it runs (queued: on the scheduler)
    # Dask's own upkeep competes with the runs for the cores (measured 27 ms of CPU per variant in
    # the workers and 17 ms in the client and scheduler, ~10 % of a 0.4 s run): no statistical
    # profiler sampling the running variant's stack every 10 ms, the system monitor every 2 s
    # instead of 0.5 s, the memory monitor (the memory limit) every 0.5 s instead of 0.1 s
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "500ms",
}


def check_variant_timeout(seconds) -> float | None:
    """None, or the timeout as a float > 0 (ConfigError in one line otherwise)."""
    if seconds is None:
        return None
    try:
        value = float(seconds)
    except (TypeError, ValueError):
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise ConfigError(f"--variant-timeout {seconds}: give the seconds a variant's run may last, a number > 0")
    return value


def write_table(table, path) -> str:
    """The results table to ``path``: Parquet (pyarrow) or CSV by extension, atomically
    (orchestrator.outputs: a regular file or nothing, never half written)."""
    ext = os.path.splitext(str(path))[1].lower()
    if ext == ".parquet":
        buf = io.BytesIO()
        table.to_parquet(buf, engine="pyarrow", index=False)
        return write_atomic(path, buf.getvalue(), what="--out")
    if ext == ".csv":
        return write_atomic(path, table.to_csv(index=False), what="--out")
    raise ConfigError(f"--out {path}: give a .parquet or .csv file (the format follows the extension)")
