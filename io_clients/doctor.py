"""``rtcosim doctor``: is this machine ready for real-time runs? Read-only checks.

Each check reads one source of the kernel (under the ``proc`` and ``sys`` roots, which
the tests point at fixture trees) and gives a ``Check``: OK, or WARN with the one thing
to change. Nothing here changes the machine; the SCHED_FIFO check tries the policy in a
short-lived child process, never in the caller.

Call order: ``run_checks(...)`` returns the list; ``format_checks`` prints it;
``exit_code`` is 0 when every check is OK, 1 otherwise.
"""
from __future__ import annotations

import os
import resource
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

__all__ = ["Check", "run_checks", "format_checks", "exit_code", "parse_cpulist", "steal_fraction",
           "check_governor", "check_smt", "check_isolation", "check_timer_slack", "check_rt_throttling",
           "check_memlock", "check_steal", "check_wakeup", "check_sched_fifo", "check_cpus"]

MEMLOCK_NEEDED = 512 << 20  # a worker's resident set (Python, numpy, FMUs, the RTDB) locked by --rt-priority
STEAL_LIMIT = 0.01  # a host taking more than 1 % of the vCPUs' time preempts ticks


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    found: str  # what the machine has
    change: str = ""  # WARN only: what to change, one line


def _read(path: Path) -> str | None:
    try:
        return path.read_text().strip()
    except OSError:
        return None


def parse_cpulist(text: str) -> list[int]:
    """The kernel's cpu list format ("0-3,8,10-11") as a sorted list; "" is none."""
    cpus: set[int] = set()
    for part in text.strip().split(","):
        part = part.strip()
        if not part:
            continue
        lo, _, hi = part.partition("-")
        cpus.update(range(int(lo), int(hi or lo) + 1))
    return sorted(cpus)


def check_governor(sys_root: Path) -> Check:
    files = sorted((sys_root / "devices/system/cpu").glob("cpu[0-9]*/cpufreq/scaling_governor"))
    governors = {f.parent.parent.name: _read(f) for f in files}
    if not governors:
        return Check("governor", True, "no cpufreq scaling exposed (fixed frequency or a virtual machine)")
    slow = sorted(c for c, g in governors.items() if g != "performance")
    if not slow:
        return Check("governor", True, f"performance on all {len(governors)} CPUs")
    return Check("governor", False, f"{governors[slow[0]]} on {', '.join(slow)}",
                 "set the performance governor: cpupower frequency-set -g performance")


def check_smt(sys_root: Path) -> Check:
    active = _read(sys_root / "devices/system/cpu/smt/active")
    if active is None:
        return Check("smt", True, "not reported by the kernel")
    if active == "0":
        return Check("smt", True, "off (no hyper-thread sibling shares a worker's core)")
    return Check("smt", False, "on: a hyper-thread sibling shares each worker's core",
                 "turn SMT off (nosmt on the kernel command line) or keep the siblings of --cpus idle")


def check_isolation(proc_root: Path, sys_root: Path) -> Check:
    isolated = parse_cpulist(_read(sys_root / "devices/system/cpu/isolated") or "")
    cmdline = (_read(proc_root / "cmdline") or "").split()
    nohz = next((a.split("=", 1)[1] for a in cmdline if a.startswith("nohz_full=")), "")
    iso_arg = next((a.split("=", 1)[1] for a in cmdline if a.startswith("isolcpus=")), "")
    if not isolated and iso_arg:  # isolcpus=domain,managed_irq,2-3: the flags come first
        isolated = parse_cpulist(",".join(p for p in iso_arg.split(",") if p[:1].isdigit()))
    nohz_cpus = parse_cpulist(nohz) if nohz else []
    if isolated:
        found = f"isolated CPUs {_cpulist(isolated)}" + (f", nohz_full {_cpulist(nohz_cpus)}" if nohz_cpus else "")
        return Check("isolation", True, found + f" (run with --cpus {','.join(map(str, isolated))})")
    return Check("isolation", False, "no isolated CPUs (the scheduler puts other work on the workers' cores)",
                 "add isolcpus=2,3 nohz_full=2,3 to the kernel command line (or a cgroup cpuset) and run "
                 "with --cpus 2,3")


def _cpulist(cpus: list[int]) -> str:
    return ",".join(map(str, cpus))


def _timer_slack_ns() -> int | None:
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        value = libc.prctl(30, 0, 0, 0, 0)  # PR_GET_TIMERSLACK
    except (OSError, AttributeError):
        return None
    return value if value >= 0 else None


def check_timer_slack(slack_ns: int | None) -> Check:
    if slack_ns is None:
        return Check("timer slack", False, "PR_GET_TIMERSLACK not available",
                     "a kernel without prctl timer slack delays every wake-up by up to 50 us")
    if slack_ns <= 1000:
        return Check("timer slack", True, f"{slack_ns} ns")
    return Check("timer slack", True, f"{slack_ns} ns in this shell; the real-time workers set 1 ns themselves "
                 "(PR_SET_TIMERSLACK)")


def check_rt_throttling(proc_root: Path) -> Check:
    text = _read(proc_root / "sys/kernel/sched_rt_runtime_us")
    if text is None:
        return Check("rt throttling", True, "not reported by the kernel")
    runtime = int(text)
    if runtime < 0:
        return Check("rt throttling", True, "off (sched_rt_runtime_us = -1)")
    period = int(_read(proc_root / "sys/kernel/sched_rt_period_us") or 1000000)
    return Check("rt throttling", False,
                 f"SCHED_FIFO tasks get {runtime} us of every {period} us, then the kernel stops them",
                 "on a dedicated bench: echo -1 > /proc/sys/kernel/sched_rt_runtime_us")


def _has_capability(proc_root: Path, bit: int) -> bool:
    status = _read(proc_root / "self/status") or ""
    eff = next((ln.split()[1] for ln in status.splitlines() if ln.startswith("CapEff:")), "0")
    return bool(int(eff, 16) >> bit & 1)


CAP_IPC_LOCK = 14  # lock memory beyond RLIMIT_MEMLOCK


def check_memlock(proc_root: Path, limit: tuple[int, int] | None = None) -> Check:
    soft, _hard = limit if limit is not None else resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if _has_capability(proc_root, CAP_IPC_LOCK):
        return Check("memory lock", True, "CAP_IPC_LOCK (no limit on locking and pre-faulting memory)")
    if soft == resource.RLIM_INFINITY or soft < 0:
        return Check("memory lock", True, "unlimited (workers can lock and pre-fault their memory)")
    if soft >= MEMLOCK_NEEDED:
        return Check("memory lock", True, f"{soft >> 20} MiB")
    return Check("memory lock", False, f"RLIMIT_MEMLOCK {soft >> 10} KiB: too small to lock a worker's memory",
                 "raise it: ulimit -l unlimited (or memlock in /etc/security/limits.conf)")


def steal_fraction(stat_before: str, stat_after: str) -> float:
    """The share of CPU time the host stole between two /proc/stat texts (first line)."""
    def fields(text: str) -> list[int]:
        line = text.splitlines()[0].split()
        if line[0] != "cpu" or len(line) < 9:
            raise ValueError("no aggregate cpu line with a steal column")
        return [int(x) for x in line[1:9]]  # user nice system idle iowait irq softirq steal (guest is in user)
    a, b = fields(stat_before), fields(stat_after)
    total = sum(b) - sum(a)
    return (b[7] - a[7]) / total if total > 0 else 0.0


def check_steal(proc_root: Path, seconds: float = 1.0, sleep: Callable[[float], None] = time.sleep) -> Check:
    before = _read(proc_root / "stat")
    sleep(seconds)
    after = _read(proc_root / "stat")
    if before is None or after is None:
        return Check("steal time", True, "not reported by the kernel")
    try:
        share = steal_fraction(before, after)
    except (ValueError, IndexError):
        return Check("steal time", True, "not reported by the kernel (no steal column)")
    if share <= STEAL_LIMIT:
        return Check("steal time", True, f"{share:.1%} over {seconds:g} s")
    return Check("steal time", False, f"{share:.1%} over {seconds:g} s: the host runs other guests on these vCPUs",
                 "use dedicated (pinned) vCPUs or a bare-metal machine for real-time runs")


def _wakeup_lateness(period_ns: int) -> tuple[int, int] | None:
    """The median and 99th-percentile lateness (ns) of 100 sleeps of a paced 1 kHz loop (the
    period less the margin), measured in a forked child on the last usable CPU (where
    `--cpus` puts a single worker), so this process keeps its placement; None: unknown."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            os.close(read_fd)
            if cpus:
                os.sched_setaffinity(0, {cpus[-1]})
            from orchestrator.api import wakeup_lateness_ns

            sleep = period_ns - period_ns // 10
            values = wakeup_lateness_ns(sleep, samples=100, permilles=(500, 990))
            os.write(write_fd, " ".join(map(str, values)).encode())
            os._exit(0)
        except BaseException:
            os._exit(99)
    os.close(write_fd)
    with os.fdopen(read_fd, "rb") as pipe:
        text = pipe.read().decode()
    _, status = os.waitpid(pid, 0)
    try:
        median, p99 = (int(v) for v in text.split())
    except ValueError:
        return None
    return (median, p99) if os.waitstatus_to_exitcode(status) == 0 and median >= 0 and p99 >= 0 else None


def check_wakeup(lateness: tuple[int, int] | None | str = "measure", period_ns: int = 1_000_000) -> Check:
    """Whether the paced loop's spin margin (adapted to the wake-ups: the 99th percentile
    plus 5 us, at most a tenth of the period) covers this machine's wake-ups at 1 kHz."""
    found = _wakeup_lateness(period_ns) if lateness == "measure" else lateness
    if found is None:
        return Check("wake-up", True, "not measured (no fork or no timer here)")
    median, p99 = found
    cap = period_ns // 10
    text = (f"a {period_ns * 9 // 10_000:g} us sleep wakes {median / 1e3:.0f} us late (median), {p99 / 1e3:.0f} us "
            f"(99th percentile)")
    if p99 + 5_000 <= cap:
        return Check("wake-up", True, text + f"; the 1 kHz loop spins {max(10, (p99 + 5_000) // 1000)} us before each "
                     "release to cover it (its margin adapts to the wake-ups it measures)")
    return Check("wake-up", False, text + f": more than the spin margin covers at 1 kHz ({cap // 1000} us, a tenth "
                 "of the period)", "run with --busy-wait (and RT throttling off), or isolate the workers' cores "
                 "(isolcpus, nohz_full) so they do not halt between ticks")


def _fifo_permitted() -> tuple[bool, str]:
    """Try SCHED_FIFO 1 in a forked child (this process keeps its policy)."""
    if not hasattr(os, "sched_setscheduler"):
        return False, "this platform has no sched_setscheduler"
    pid = os.fork()
    if pid == 0:  # the child: try, report by exit code, never return into the caller's code
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            os._exit(0)
        except OSError as exc:
            os._exit(100 + (exc.errno or 0) % 100)
        except BaseException:
            os._exit(99)
    _, status = os.waitpid(pid, 0)
    code = os.waitstatus_to_exitcode(status)
    if code == 0:
        return True, "permitted"
    return False, os.strerror(code - 100) if code >= 100 else "failed"


def check_sched_fifo(result: tuple[bool, str] | None = None) -> Check:
    ok, why = result if result is not None else _fifo_permitted()
    if ok:
        return Check("SCHED_FIFO", True, "permitted (run with --rt-priority 80)")
    return Check("SCHED_FIFO", False, f"not permitted ({why})",
                 "grant it: run as root, setcap cap_sys_nice+ep on python, or rtprio in /etc/security/limits.conf")


def check_cpus(proc_root: Path, count: int | None = None) -> Check:
    n = count if count is not None else (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                                         else os.cpu_count() or 1)
    cpuinfo = _read(proc_root / "cpuinfo") or ""
    flags = next((ln for ln in cpuinfo.splitlines() if ln.startswith("flags")), "")
    virtual = " hypervisor" in f" {flags.split(':', 1)[-1]} "
    kind = "vCPUs (a virtual machine)" if virtual else "CPUs"
    if n < 2:
        return Check("cpus", False, f"{n} {kind}: the supervisor and the worker share one",
                     "give the machine at least 2 (better 1 + workers + 1 spare)")
    return Check("cpus", True, f"{n} {kind} usable by this process")


def run_checks(*, proc: str | os.PathLike = "/proc", sys: str | os.PathLike = "/sys", steal_seconds: float = 1.0,
               timer_slack_ns: int | None | str = "measure", memlock: tuple[int, int] | None = None,
               fifo: tuple[bool, str] | None = None, cpu_count: int | None = None,
               sleep: Callable[[float], None] = time.sleep,
               wakeup: tuple[int, int] | None | str = "measure") -> list[Check]:
    """Every check, in a fixed order. The keyword options stand in for what is measured
    from this process (the tests pass them); by default each is measured."""
    proc_root, sys_root = Path(proc), Path(sys)
    slack = _timer_slack_ns() if timer_slack_ns == "measure" else timer_slack_ns
    return [check_governor(sys_root), check_smt(sys_root), check_isolation(proc_root, sys_root),
            check_timer_slack(slack), check_rt_throttling(proc_root), check_memlock(proc_root, memlock),
            check_steal(proc_root, steal_seconds, sleep), check_wakeup(wakeup), check_sched_fifo(fifo),
            check_cpus(proc_root, cpu_count)]


def format_checks(checks: list[Check]) -> str:
    width = max(len(c.name) for c in checks)
    lines = []
    for c in checks:
        line = f"{'OK  ' if c.ok else 'WARN'}  {c.name:<{width}}  {c.found}"
        if not c.ok and c.change:
            line += f"; {c.change}"
        lines.append(line)
    return "\n".join(lines)


def exit_code(checks: list[Check]) -> int:
    return 0 if all(c.ok for c in checks) else 1
