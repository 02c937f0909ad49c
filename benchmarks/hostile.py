"""Hostile inputs: the generators of tests/hostile_cases.py (broken and malicious SSD XML
through ``validate``, external SSV parameter sets and SSM mappings through ``validate``,
modelDescription.xml inside an FMU through ``info``/``validate``, I/O mapping files through
``io check``, TeimOrbit files through ``data check|show``, JSON scenarios through
``run --scenario``, MCAP recordings through ``rec info``, absurd values of ``run``'s
options) run for a fixed number of attempts each, with fixed seeds, in this process
(``io_clients.cli.main``) and a few in child processes; counted per target:

* internal errors: "internal error" or a traceback on stderr (every other exit is a
  judged answer, an error or not);
* hangs: a case that took longer than 20 s (stopped there);
* leaks: rtcosim temporary folders (``rtcosim-*``) and ``.rtcosim-*`` temp files left in a
  TMPDIR of the benchmark's own (and beside the outputs) after the cases.

    python benchmarks/hostile.py            # 400 attempts per target (about 30 s)
    python benchmarks/hostile.py --quick    # 60 per target

The last line is ``headline: hostile inputs: internal errors = N, leaks = N, hangs = N``
(target 0, 0, 0).
"""
from __future__ import annotations

import argparse
import collections
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.fmus.build import build_test_fmus  # noqa: E402
from tests.hostile_cases import Workbench, leftovers, private_tmpdir, run_cli, run_subprocess  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="60 attempts per target instead of 400")
    ap.add_argument("--attempts", type=int, help="attempts per target")
    ap.add_argument("--children", type=int, default=3, help="of them, run in child processes (default 3)")
    ap.add_argument("--seed", default="rtcosim", help="seed prefix (default: fixed, so runs are comparable)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print each bad case")
    args = ap.parse_args(argv)
    attempts = args.attempts or (60 if args.quick else 400)
    fmus = build_test_fmus(Path(__file__).resolve().parents[1] / "build" / "test-fmus")
    totals = collections.Counter()
    with tempfile.TemporaryDirectory(prefix="hostile-bench-") as root:
        root = Path(root)
        tmp = root / "tmp"
        tmp.mkdir()
        with private_tmpdir(tmp):
            wb = Workbench(root / "work", fmus)
            print(f"{'target':<18} {'attempts':>8} {'exit 0':>7} {'errors':>7} {'internal':>8} {'hangs':>6} "
                  f"{'leaks':>6} {'max [s]':>8}")
            for target in Workbench.TARGETS:
                c = collections.Counter()
                slowest = 0.0
                for i in range(attempts):
                    case = getattr(wb, target)(random.Random(f"{args.seed}-{target}-{i}"))
                    if case is None:
                        c["skipped"] += 1
                        continue
                    argv, files = case
                    child = i < args.children and not any("\x00" in str(a) for a in argv)
                    before = set(leftovers(tmp))
                    out = run_subprocess(argv, tmpdir=tmp) if child else run_cli(argv)
                    for f in files:
                        f.unlink(missing_ok=True)
                    c["attempts"] += 1
                    slowest = max(slowest, out.seconds)
                    leaked = (set(leftovers(tmp)) - before) | set(leftovers(wb.folder))
                    bad = []
                    if out.hung:
                        c["hangs"] += 1
                        bad.append("hang")
                    elif out.internal:
                        c["internal"] += 1
                        bad.append("internal error")
                    elif out.code == 0:
                        c["ok"] += 1
                    else:
                        c["errors"] += 1
                    if leaked:
                        c["leaks"] += len(leaked)
                        bad.append(f"left {sorted(leaked)}")
                        for name in leaked:  # counted once
                            for folder in (tmp, wb.folder):
                                p = folder / name
                                if p.is_dir():
                                    import shutil
                                    shutil.rmtree(p, ignore_errors=True)
                                elif p.exists():
                                    p.unlink()
                    if bad and args.verbose:
                        print(f"  {', '.join(bad)}: {out.describe()}")
                print(f"{target:<18} {c['attempts']:>8} {c['ok']:>7} {c['errors']:>7} {c['internal']:>8} "
                      f"{c['hangs']:>6} {c['leaks']:>6} {slowest:>8.2f}")
                totals.update(c)
    print(f"{'total':<18} {totals['attempts']:>8} {totals['ok']:>7} {totals['errors']:>7} {totals['internal']:>8} "
          f"{totals['hangs']:>6} {totals['leaks']:>6}")
    print(f"headline: hostile inputs: internal errors = {totals['internal']}, leaks = {totals['leaks']}, "
          f"hangs = {totals['hangs']}")
    return 0


if __name__ == "__main__":
    t0 = time.monotonic()
    code = main()
    print(f"({time.monotonic() - t0:.0f} s)", file=sys.stderr)
    sys.exit(code)
