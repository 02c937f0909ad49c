"""``rtcosim sweep``: run the variants of a design on Dask and write their metrics (io_clients.sweep)."""
from __future__ import annotations

import math
import sys

from orchestrator.errors import ConfigError


def _cmd_sweep(args) -> int:
    from io_clients.sweep import Sweep
    from io_clients.sweep.design import parse_param
    from io_clients.sweep.metrics import parse_metric_option

    if not args.metric:
        raise ConfigError("sweep: give at least one --metric NAME=EXPR, e.g. --metric v_end=final(chassis.vx)")
    metrics = {}
    for text in args.metric:
        m = parse_metric_option(text)
        if m.name in metrics:
            raise ConfigError(f"--metric {text}: the name {m.name} is given twice; give each metric its own name")
        metrics[m.name] = m.text
    specs = [parse_param(p) for p in args.param or []]
    if not specs:
        raise ConfigError("sweep: give at least one --param NAME=lo:hi:n, NAME=a,b,c or (with --lhs) NAME=lo:hi")
    if args.stop_time is not None and math.isinf(args.stop_time):
        raise ConfigError("--stop-time none: every variant of a sweep must end; give a stop time in seconds")
    if args.seed is not None and args.lhs is None:
        raise ConfigError("--seed needs --lhs N (it seeds the Latin hypercube)")
    if args.workers is not None and args.workers < 0:
        raise ConfigError(f"--workers {args.workers}: give 0 (in this process) or a number of worker processes")
    if args.scheduler and args.workers:
        raise ConfigError("--scheduler and --workers: a running scheduler has its own workers; give one of them")
    from io_clients.sweep.sweep import check_variant_timeout

    timeout = check_variant_timeout(args.variant_timeout)
    if timeout is not None and args.workers == 0:
        raise ConfigError(f"--variant-timeout {args.variant_timeout}: needs Dask workers (a hung FMU cannot be "
                          "stopped inside this process); leave --workers 0 out or give --workers N")
    sweep = Sweep(args.system, params=specs, metrics=metrics, scenario=args.scenario, stop_time=args.stop_time,
                  step=args.step, lhs=args.lhs, seed=args.seed, out=args.out)
    where = args.scheduler or ("this process" if args.workers == 0 else "a local Dask cluster")
    print(f"sweep: {len(sweep)} variants of {args.system} on {where}", file=sys.stderr)
    table = sweep.run(workers=args.workers, scheduler=args.scheduler,
                      progress=False if args.no_progress else None, variant_timeout=timeout)
    ok = int((table["status"] == "ok").sum())
    bad = len(table) - ok
    rate = len(table) / sweep.elapsed * 60 if sweep.elapsed else math.inf
    print(table.drop(columns=["message", "worker"]).to_string(index=False, max_rows=40))
    for _, row in table[table["status"] != "ok"].iterrows():
        print(f"variant {row['variant']}: {row['status']}: {row['message']}", file=sys.stderr)
    print(f"{len(table)} variants: {ok} ok, {bad} failed, in {sweep.elapsed:.1f} s ({rate:.0f} runs per minute)"
          + (f"; wrote {args.out}" if args.out else ""))
    return 1 if bad else 0


def register(sub) -> None:
    from io_clients.cli.system import _stop_time

    p = sub.add_parser("sweep", help="run a grid, list or Latin hypercube of parameter variants on Dask and "
                       "tabulate metrics of each run")
    p.add_argument("system", help=".ssp archive, .ssd file, OspSystemStructure.xml or a bare .fmu")
    p.add_argument("--param", action="append", metavar="NAME=SPEC",
                   help="a swept parameter: lo:hi:n (grid of n values, ends included), a,b,c (a list), "
                        "v (held), lo:hi (a range, with --lhs); repeatable: the grid is every combination")
    p.add_argument("--metric", action="append", metavar="NAME=EXPR",
                   help="a metric of each run, e.g. v_end=final(vx), peak=max(abs(yaw_rate)), "
                        "d=at(distance,6)-at(distance,0.5) (functions: max min mean final initial rms integral at "
                        "time_above time_below abs sqrt); repeatable")
    p.add_argument("--scenario", metavar="FILE.json", help="input profiles and initial values of every run")
    p.add_argument("--stop-time", type=_stop_time, metavar="T", help="stop time [s] (default: the scenario's, "
                   "else the system's)")
    p.add_argument("--step", type=float, help="base communication step [s]")
    p.add_argument("--lhs", type=int, metavar="N", help="a Latin hypercube of N variants over the lo:hi ranges "
                   "(scipy.stats.qmc) instead of a grid")
    p.add_argument("--seed", type=int, metavar="S", help="seed of --lhs (the same seed, the same variants)")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of the local Dask cluster "
                   "(default: one per core); 0: one after another in this process, without Dask")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786", help="run on a running Dask scheduler's workers "
                   "(they must see the system's files at the same paths)")
    p.add_argument("--variant-timeout", metavar="S", help="a variant whose run lasts longer than S seconds of wall "
                   "time is recorded as failed ('timed out after S s'), its worker process ended and restarted; "
                   "the sweep goes on (needs Dask workers)")
    p.add_argument("--out", metavar="results.parquet", help="write the table: .parquet (pyarrow) or .csv, atomically")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: one on a terminal)")
    p.set_defaults(handler=_cmd_sweep)
