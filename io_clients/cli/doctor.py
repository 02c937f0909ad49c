"""``rtcosim doctor``: check this machine for real-time runs (read-only; io_clients/doctor.py)."""
from __future__ import annotations

from orchestrator.errors import ConfigError


def _cmd_doctor(args) -> int:
    from io_clients.doctor import exit_code, format_checks, run_checks

    if not 0 < args.steal_seconds <= 60:
        raise ConfigError(f"--steal-seconds {args.steal_seconds}: give more than 0 and at most 60")
    checks = run_checks(steal_seconds=args.steal_seconds)
    print(format_checks(checks))
    return exit_code(checks)


def register(sub) -> None:
    p = sub.add_parser("doctor", help="check this machine for real-time runs: governor, SMT, isolated cores, timer "
                       "slack, RT throttling, memory lock, steal time, SCHED_FIFO, CPUs (exit 1 on any WARN)")
    p.add_argument("--steal-seconds", type=float, default=1.0, metavar="S",
                   help="how long to sample the host's steal time (default 1 s)")
    p.set_defaults(handler=_cmd_doctor)
