"""Benchmark of the DataAccess TeimOrbit reader (and writer, and JSON for comparison).

Generates a 2,000-line tyre property file that looks like a real MF 6.1 .tir (header,
[UNITS], model/dimension/vertical blocks, coefficient blocks with trailing comments,
whole-line comments, a [SHAPE] table and measured-curve blocks with sub-block tables),
then times, as the median of repeats:

* parse:  bytes -> Document (decoding included, file I/O not)
* write:  Document -> TeimOrbit bytes
* json read / json write of the same document

Then the memory a parse takes for a file of very many keys (2 million keys, 64 MB; with
--quick 200,000 keys, 6.4 MB), in a fresh child process: the growth of its peak resident
size (ru_maxrss) over the parse, as a multiple of the file's size (target: under 10x).

    python benchmarks/dataaccess.py            # full (about 1 min)
    python benchmarks/dataaccess.py --quick    # a few seconds

The last line is ``headline: parse 2000-line tir = X ms`` (target: under 20 ms).
"""
from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator.dataaccess import dump_bytes, from_json, parse_bytes, to_json  # noqa: E402

TARGET_LINES = 2000


def generate_tir(lines: int = TARGET_LINES, seed: int = 61) -> bytes:
    """A realistic-looking MF 6.1 tyre file of exactly ``lines`` lines (CRLF, as many are)."""
    rnd = random.Random(seed)
    out: list[str] = []

    def rule(name: str) -> None:
        out.append("$" + "-" * (70 - len(name)) + name)

    def attr(key: str, value: str, comment: str = "") -> None:
        line = f"{key:<25}= {value:<27}"
        out.append(line + (f"${comment}" if comment else "").rstrip())

    def num() -> str:
        v = rnd.uniform(-2.0, 2.0) * 10 ** rnd.randint(-4, 1)
        return f"{v:.6g}" if rnd.random() < 0.8 else f"{v:.4e}"

    out += ["[MDI_HEADER]", "FILE_TYPE                ='tir'", "FILE_VERSION             = 3.0",
            "FILE_FORMAT              ='ASCII'", "! : TIRE_VERSION :      MF61",
            "! : COMMENT :      benchmark tyre 225/50R17 (generated)", "$"]
    rule("units")
    out.append("[UNITS]")
    for k, v in (("LENGTH", "meter"), ("FORCE", "newton"), ("ANGLE", "radians"), ("MASS", "kg"),
                 ("TIME", "second")):
        out.append(f" {k:<20}= '{v}'")
    rule("model")
    out.append("[MODEL]")
    attr("FITTYP", "61", "Magic Formula version number")
    attr("TYRESIDE", "'LEFT'", "Mounted side of tyre at vehicle/test bench")
    attr("LONGVL", "16.7", "Measurement speed")
    attr("VXLOW", "1", "Lower boundary of slip calculation")
    rule("dimension")
    out.append("[DIMENSION]")
    for k, v, c in (("UNLOADED_RADIUS", "0.3135", "Free tyre radius"), ("WIDTH", "0.205", "Nominal width"),
                    ("ASPECT_RATIO", "0.60", "Nominal aspect ratio"), ("RIM_RADIUS", "0.1905", "Rim radius"),
                    ("RIM_WIDTH", "0.195", "Rim width")):
        attr(k, v, c)
    rule("shape")
    out.append("[SHAPE]")
    out.append("{radial width}")
    for i in range(12):
        out.append(f" {1.0 - 0.01 * i:.2f}    {i / 11:.3f}")
    rule("vertical")
    out.append("[VERTICAL]")
    attr("FNOMIN", "4000", "Nominal wheel load")
    attr("VERTICAL_STIFFNESS", "2.09651e+005", "Tyre vertical stiffness")
    attr("VERTICAL_DAMPING", "50", "Tyre vertical damping")
    for k in ("BREFF", "DREFF", "FREFF", "Q_RE0", "Q_V1", "Q_V2", "Q_FZ2", "Q_FCX", "Q_FCY", "PFZ1"):
        attr(k, num(), "Vertical model coefficient")

    families = [("LONGITUDINAL_COEFFICIENTS", "X"), ("OVERTURNING_COEFFICIENTS", "X"),
                ("LATERAL_COEFFICIENTS", "Y"), ("ROLLING_COEFFICIENTS", "Y"), ("ALIGNING_COEFFICIENTS", "Z"),
                ("TURNSLIP_COEFFICIENTS", "P")]
    remaining = lines - len(out)
    curves_budget = remaining * 3 // 10          # about 30 % table rows
    coeff_budget = remaining - curves_budget
    per_family = coeff_budget // len(families)
    for name, axis in families:
        start = len(out)
        rule(name.lower())
        out.append(f"[{name}]")
        i = 0
        while len(out) - start < per_family:
            i += 1
            letter = "PQRS"[i % 4]
            kind = "CDEKHVBT"[(i // 4) % 8]
            if i % 25 == 0:
                out.append(f"$ {kind}-factor group {i // 25}")
                continue
            attr(f"{letter}{kind}{axis}{i}", num(), f"Coefficient {letter}{kind}{axis}{i} of the {name.lower()}")
    while len(out) < lines - 8:
        n = len([ln for ln in out if ln.startswith("[MEASURED_")]) + 1
        rule(f"measured_fx_{n}")
        out.append(f"[MEASURED_FX_{n}]")
        attr("FZ", str(1000 * n), "Vertical load of the measurement")
        out.append("(DATA)")
        out.append("{ kappa  <no_units>   fx <force>   mz <torque> }")
        rows = min(60, lines - 8 - len(out))
        for r in range(max(rows, 1)):
            k = -0.3 + 0.6 * r / 59
            out.append(f"  {k: .5f}  {4000 * n * k / (0.05 + abs(k)): .6e}  {rnd.uniform(-50, 50): .4f}")
    rule("end")
    out.append("[LOADED_RADIUS_COEFFICIENTS]")
    while len(out) < lines:
        attr(f"QFZ{len(out) % 7 + 1}", num(), "Loaded radius coefficient")
    out = out[:lines]
    return ("\r\n".join(out) + "\r\n").encode("ascii")


def median_ms(fn, repeats: int) -> float:
    fn()                                     # warm up (regex compile, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


_MEMORY_CHILD = r"""
import gc, resource, sys
sys.path.insert(0, sys.argv[1])
from orchestrator.dataaccess import parse_bytes
keys = int(sys.argv[2])
# 32 bytes a line, as the 64 MB file of 2 million keys that issue 15 reports
data = ("[MODEL]\n" + "".join(f"PARAM_{k:07d} = {0.5 + k * 1e-7:.12f}\n" for k in range(keys))).encode()
gc.collect()
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
doc = parse_bytes(data, "many.tir")
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
assert sum(1 for _ in doc.iter_attributes()) == keys
print(len(data), (after - before) * 1024)
"""


def memory_of_many_keys(keys: int) -> tuple[int, int]:
    """(file bytes, peak resident growth in bytes) of parsing a file of ``keys`` keys."""
    import subprocess

    out = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(Path(__file__).resolve().parents[1]), str(keys)],
                         capture_output=True, text=True, check=True).stdout.split()
    return int(out[0]), int(out[1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (finishes in a few seconds)")
    ap.add_argument("--lines", type=int, default=TARGET_LINES)
    args = ap.parse_args(argv)
    repeats = 15 if args.quick else 101

    data = generate_tir(args.lines)
    n_lines = data.count(b"\n")
    doc = parse_bytes(data, "bench.tir")
    assert dump_bytes(doc) == data, "round trip of the generated file is not byte-identical"
    js = to_json(doc)
    assert from_json(js, "bench.json") == doc
    n_attr = sum(1 for _ in doc.iter_attributes())
    n_rows = sum(len(t.rows) for *_, t in doc.iter_tables())

    results = [
        ("parse .tir (bytes -> Document)", median_ms(lambda: parse_bytes(data, "bench.tir"), repeats), len(data)),
        ("write .tir (Document -> bytes)", median_ms(lambda: dump_bytes(doc), repeats), len(data)),
        ("read .json (str -> Document)", median_ms(lambda: from_json(js, "bench.json"), repeats), len(js)),
        ("write .json (Document -> str)", median_ms(lambda: to_json(doc), repeats), len(js)),
    ]
    print(f"generated: {n_lines} lines, {len(data)} bytes, {len(doc.blocks)} blocks, {n_attr} attributes, "
          f"{n_rows} table rows; median of {repeats} runs")
    print(f"{'operation':<34} {'median ms':>10} {'MB/s':>8}")
    for name, ms, size in results:
        print(f"{name:<34} {ms:>10.2f} {size / ms / 1e3:>8.1f}")
    keys = 200_000 if args.quick else 2_000_000
    size, growth = memory_of_many_keys(keys)
    print(f"memory: parse of a {size / 1e6:.1f} MB file of {keys} keys: peak resident growth {growth / 1e6:.0f} MB "
          f"= {growth / size:.1f}x the file (target under 10x)")
    print(f"headline: parse {n_lines}-line tir = {results[0][1]:.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
