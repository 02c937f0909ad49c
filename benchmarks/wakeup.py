"""How late a paced sleep wakes on this machine, by the sleep's length: what the tick loop's
adaptive spin margin covers (orchestrator/engine/spin_adapt.h).

On the last usable CPU (where `--cpus` puts a single worker), at SCHED_FIFO 80 with timer
slack 1 ns when permitted (else as it is), absolute sleeps on CLOCK_MONOTONIC of each
length, the overshoot of each. On a virtual machine the host polls a halted vCPU for a
while (KVM halt polling, 200 us by default), so short sleeps wake within a few us and
those of most of a 1 ms period far later: a margin measured with the short ones is too
short at 1 kHz. The loop's margin is the 99th percentile + 5 us, at most a tenth of the
period; the last column says whether that covers it.

    python benchmarks/wakeup.py [--quick]
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.api import wakeup_lateness_ns  # noqa: E402

SLEEPS_US = (100, 200, 300, 500, 900, 2000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="200 sleeps per length instead of 2,000")
    args = ap.parse_args()
    samples = 200 if args.quick else 2000
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[-1]})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(80))
        where = f"CPU {cpus[-1]}, SCHED_FIFO 80"
    except OSError:
        where = f"CPU {cpus[-1]}, normal priority (SCHED_FIFO not permitted)"
    print(f"wake-up lateness of absolute sleeps, {samples} per length, {where} [us]")
    print(f"{'sleep':>8} {'p10':>7} {'median':>7} {'p90':>7} {'p99':>7} {'p99.9':>7}   margin covers it (period = sleep / 0.9)")
    p99_at_1khz = None
    for us in SLEEPS_US:
        values = wakeup_lateness_ns(us * 1000, samples=samples, permilles=(100, 500, 900, 990, 999))  # one series
        lo, med, p90, p99, p999 = (v / 1e3 for v in values)
        period_us = us / 0.9
        margin = min(max(10.0, p99 + 5.0), max(10.0, period_us / 10))
        print(f"{us:>6} us {lo:>7.1f} {med:>7.1f} {p90:>7.1f} {p99:>7.1f} {p999:>7.1f}   "
              f"{'yes' if p99 + 5.0 <= margin + 1e-9 else 'no'} (margin {margin:.0f} us)")
        if us == 900:
            p99_at_1khz = p99
    print(f"headline: 1 kHz sleep wake-up lateness p99 = {p99_at_1khz:.1f} us")


if __name__ == "__main__":
    main()
