"""rtcosim doctor: every check parses its kernel source from fixture trees written here
(the /proc and /sys roots are parameters), and one real run on this machine."""
from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from io_clients import doctor as D

ROOT = Path(__file__).resolve().parents[1]


def _write(root: Path, rel: str, text: str) -> None:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)


def _by_name(checks):
    return {c.name: c for c in checks}


def test_cpulist_format():
    assert D.parse_cpulist("") == []
    assert D.parse_cpulist("0-3,8,10-11\n") == [0, 1, 2, 3, 8, 10, 11]
    assert D.parse_cpulist("5") == [5]


def test_governor(tmp_path):
    assert D.check_governor(tmp_path).ok  # no cpufreq at all: nothing to change
    _write(tmp_path, "devices/system/cpu/cpu0/cpufreq/scaling_governor", "performance\n")
    _write(tmp_path, "devices/system/cpu/cpu1/cpufreq/scaling_governor", "powersave\n")
    c = D.check_governor(tmp_path)
    assert not c.ok and "powersave on cpu1" in c.found and "performance" in c.change
    _write(tmp_path, "devices/system/cpu/cpu1/cpufreq/scaling_governor", "performance\n")
    c = D.check_governor(tmp_path)
    assert c.ok and "all 2 CPUs" in c.found


def test_smt(tmp_path):
    _write(tmp_path, "devices/system/cpu/smt/active", "1\n")
    assert not D.check_smt(tmp_path).ok
    _write(tmp_path, "devices/system/cpu/smt/active", "0\n")
    assert D.check_smt(tmp_path).ok


def test_isolation_from_sys_and_cmdline(tmp_path):
    proc, sys_ = tmp_path / "proc", tmp_path / "sys"
    _write(proc, "cmdline", "quiet console=ttyS0\n")
    _write(sys_, "devices/system/cpu/isolated", "\n")
    c = D.check_isolation(proc, sys_)
    assert not c.ok and "isolcpus" in c.change and "--cpus" in c.change
    _write(sys_, "devices/system/cpu/isolated", "2-3\n")
    _write(proc, "cmdline", "quiet isolcpus=2-3 nohz_full=2-3 rcu_nocbs=2-3\n")
    c = D.check_isolation(proc, sys_)
    assert c.ok and "isolated CPUs 2,3" in c.found and "nohz_full 2,3" in c.found and "--cpus 2,3" in c.found
    # an older kernel without the sysfs file: isolcpus with its flags on the command line
    (sys_ / "devices/system/cpu/isolated").unlink()
    _write(proc, "cmdline", "isolcpus=domain,managed_irq,1,3\n")
    c = D.check_isolation(proc, sys_)
    assert c.ok and "isolated CPUs 1,3" in c.found


def test_timer_slack():
    assert D.check_timer_slack(1).ok and "1 ns" in D.check_timer_slack(1).found
    c = D.check_timer_slack(50000)
    assert c.ok and "50000 ns" in c.found  # the workers lower their own
    assert not D.check_timer_slack(None).ok


def test_rt_throttling(tmp_path):
    _write(tmp_path, "sys/kernel/sched_rt_runtime_us", "950000\n")
    _write(tmp_path, "sys/kernel/sched_rt_period_us", "1000000\n")
    c = D.check_rt_throttling(tmp_path)
    assert not c.ok and "950000 us of every 1000000 us" in c.found and "-1" in c.change
    _write(tmp_path, "sys/kernel/sched_rt_runtime_us", "-1\n")
    assert D.check_rt_throttling(tmp_path).ok


def test_memlock(tmp_path):
    _write(tmp_path, "self/status", "Name:\tpython\nCapEff:\t0000000000000000\n")
    c = D.check_memlock(tmp_path, (8 << 20, 8 << 20))
    assert not c.ok and "8192 KiB" in c.found and "ulimit -l" in c.change
    assert D.check_memlock(tmp_path, (resource.RLIM_INFINITY, resource.RLIM_INFINITY)).ok
    assert D.check_memlock(tmp_path, (1 << 30, 1 << 30)).ok
    _write(tmp_path, "self/status", "Name:\tpython\nCapEff:\t0000000000004000\n")  # bit 14: CAP_IPC_LOCK
    assert D.check_memlock(tmp_path, (8 << 20, 8 << 20)).ok


def test_steal_over_a_sampled_interval(tmp_path):
    # user nice system idle iowait irq softirq steal guest guest_nice: 1000 jiffies pass, 50 stolen
    before = "cpu  100 0 50 800 0 0 0 50 0 0\ncpu0 1 2 3\n"
    after = "cpu  500 0 100 1300 0 0 0 100 0 0\ncpu0 1 2 3\n"
    assert D.steal_fraction(before, after) == pytest.approx(50 / 1000)
    texts = iter([before, after])

    def sleep(_s):  # the second sample is written while the check waits
        _write(tmp_path, "stat", next(texts))
    _write(tmp_path, "stat", next(texts))
    sleep_calls = []
    c = D.check_steal(tmp_path, 1.0, sleep=lambda s: (sleep_calls.append(s), sleep(s)))
    assert sleep_calls == [1.0]
    assert not c.ok and "5.0%" in c.found
    _write(tmp_path, "stat", "cpu  100 0 50 800 0 0 0 50 0 0\n")
    c = D.check_steal(tmp_path, 1.0, sleep=lambda s: _write(tmp_path, "stat", "cpu  600 0 50 1300 0 0 0 51 0 0\n"))
    assert c.ok and "0.1%" in c.found


def test_wakeup_against_the_spin_margin_at_1_khz():
    # the margin is the 99th percentile + 5 us, at most a tenth of the 1 ms period (100 us)
    c = D.check_wakeup((10_000, 42_000))
    assert c.ok and "10 us late (median), 42 us" in c.found and "spins 47 us" in c.found
    c = D.check_wakeup((1_000, 2_000))
    assert c.ok and "spins 10 us" in c.found  # never below 10 us
    c = D.check_wakeup((20_000, 96_000))  # 96 + 5 > 100: the margin cannot cover it
    assert not c.ok and "more than the spin margin covers" in c.found and "--busy-wait" in c.change
    assert D.check_wakeup(None).ok and "not measured" in D.check_wakeup(None).found


def test_wakeup_measured_in_a_child_on_this_machine():
    median, p99 = D._wakeup_lateness(1_000_000)
    assert 0 <= median <= p99  # what it is depends on the machine; the order does not


def test_sched_fifo_and_cpus(tmp_path):
    assert D.check_sched_fifo((True, "permitted")).ok
    c = D.check_sched_fifo((False, "Operation not permitted"))
    assert not c.ok and "Operation not permitted" in c.found and "cap_sys_nice" in c.change
    _write(tmp_path, "cpuinfo", "processor\t: 0\nflags\t\t: fpu vme hypervisor lm\n")
    c = D.check_cpus(tmp_path, 2)
    assert c.ok and "2 vCPUs" in c.found
    _write(tmp_path, "cpuinfo", "processor\t: 0\nflags\t\t: fpu vme lm\n")
    assert not D.check_cpus(tmp_path, 1).ok and "1 CPUs" in D.check_cpus(tmp_path, 1).found


def test_all_checks_on_a_ready_fixture_machine(tmp_path):
    proc, sys_ = tmp_path / "proc", tmp_path / "sys"
    _write(sys_, "devices/system/cpu/cpu0/cpufreq/scaling_governor", "performance\n")
    _write(sys_, "devices/system/cpu/smt/active", "0\n")
    _write(sys_, "devices/system/cpu/isolated", "1\n")
    _write(proc, "cmdline", "isolcpus=1 nohz_full=1\n")
    _write(proc, "sys/kernel/sched_rt_runtime_us", "-1\n")
    _write(proc, "self/status", "CapEff:\t0000000000000000\n")
    _write(proc, "stat", "cpu  1 0 0 1 0 0 0 0 0 0\n")
    _write(proc, "cpuinfo", "flags\t: fpu\n")
    checks = D.run_checks(proc=proc, sys=sys_, steal_seconds=0.01, timer_slack_ns=1,
                          memlock=(resource.RLIM_INFINITY, resource.RLIM_INFINITY), fifo=(True, "permitted"),
                          cpu_count=4, wakeup=(3_000, 8_000))
    assert [c.name for c in checks] == ["governor", "smt", "isolation", "timer slack", "rt throttling",
                                        "memory lock", "steal time", "wake-up", "SCHED_FIFO", "cpus"]
    assert all(c.ok for c in checks) and D.exit_code(checks) == 0
    _write(proc, "sys/kernel/sched_rt_runtime_us", "950000\n")
    checks = D.run_checks(proc=proc, sys=sys_, steal_seconds=0.01, timer_slack_ns=1, memlock=(1 << 30, 1 << 30),
                          fifo=(True, "permitted"), cpu_count=4, wakeup=(3_000, 8_000))
    assert D.exit_code(checks) == 1
    lines = D.format_checks(checks).splitlines()
    assert len(lines) == 10 and [ln.split()[0] for ln in lines].count("WARN") == 1


def test_real_run_of_the_command():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "io_clients.cli", "doctor", "--steal-seconds", "0.2"],
                       capture_output=True, text=True, env=env, timeout=60)
    lines = r.stdout.splitlines()
    assert r.returncode in (0, 1) and not r.stderr
    assert len(lines) == 10 and all(ln.split()[0] in ("OK", "WARN") for ln in lines)
    wake = next(ln for ln in lines if ln.split()[1] == "wake-up")
    assert "us late (median)" in wake or "not measured" in wake
    assert r.returncode == (1 if any(ln.startswith("WARN") for ln in lines) else 0)
    bad = subprocess.run([sys.executable, "-m", "io_clients.cli", "doctor", "--steal-seconds", "0"],
                         capture_output=True, text=True, env=env, timeout=60)
    assert bad.returncode != 0 and bad.stderr.count("\n") == 1 and "--steal-seconds" in bad.stderr
