"""A rate-k component that ends the simulation part-way through its period: the run ends at the
tick the FMU reached (its lastSuccessfulTime) with that step's outputs, and every layout
(--workers 0, 1, 2) writes the same rows.

Latch (FMI 2) / Latch3 (FMI 3): x += u*h; the step reaching t_stop completes to it and ends
the simulation (tests/fmus/README.md). Here g = Latch at rate 4 (h = 0.1: it steps at 0, 0.4,
0.8, ...) with u = 1, t_stop = 0.6; c = Counter at rate 1 in another worker. g's step from 0.4
stops at 0.6 = tick 6: x(0.4) = 0.4, x(0.6) = 0.4 + 1 * 0.2 = 0.6; c.t_end(0.6) = 0.6.

With worker processes the coordinator may learn of g's end only after it has gone past tick 6
(g's step runs in the other worker meanwhile); it then puts the store back to tick 6 and drops
the rows it published past it, so the result does not depend on that timing: the runs are
repeated to meet both orders."""
from __future__ import annotations

import shutil

import pytest

from tests.test_cli import read_csv, rtcosim, write_ssd
from tests.test_workers import _annotated


def _system(tmp_path, test_fmus, name, t_stop):
    for fmu in ("Counter", name):
        shutil.copy(test_fmus[fmu], tmp_path / f"{fmu}.fmu")
    return write_ssd(tmp_path, "midperiod", [_annotated("Counter.fmu", "c", 1),
                                             _annotated(f"{name}.fmu", "g", 2, rate=4,
                                                        params={"u": 1.0, "t_stop": t_stop})],
                     [], h=0.1, stop=2.0)


def _run(ssd, out, workers):
    proc = rtcosim("run", ssd, "--workers", workers, "--out", out)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout, read_csv(out), out.read_text()


@pytest.mark.parametrize("name", ["Latch", "Latch3"])
def test_the_run_ends_at_the_tick_the_fmu_reached_in_every_layout(tmp_path, test_fmus, name):
    ssd = _system(tmp_path, test_fmus, name, 0.6)
    stdout, rows, reference = _run(ssd, tmp_path / "w0.csv", "0")
    assert "'g' asked to end the simulation" in stdout and "t=0.6 s" in stdout, stdout
    assert [float(r["time"]) for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert [float(r["g.x"]) for r in rows] == pytest.approx([0, 0, 0, 0, 0.4, 0.4, 0.6], abs=1e-12)
    assert float(rows[-1]["c.t_end"]) == pytest.approx(0.6)
    for workers in ("1",) + ("2",) * 6:
        stdout, _, text = _run(ssd, tmp_path / f"w{workers}.csv", workers)
        assert "t=0.6 s" in stdout, stdout
        assert text == reference, f"--workers {workers} differs from --workers 0"


@pytest.mark.parametrize("name", ["Latch", "Latch3"])
def test_an_end_between_ticks_ends_where_the_step_began_in_every_layout(tmp_path, test_fmus, name):
    # t_stop = 0.65 is not a tick: the step from 0.4 is dropped and the run ends at t = 0.4
    ssd = _system(tmp_path, test_fmus, name, 0.65)
    stdout, rows, reference = _run(ssd, tmp_path / "w0.csv", "0")
    assert "t=0.4 s" in stdout, stdout
    assert [float(r["time"]) for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert float(rows[-1]["g.x"]) == pytest.approx(0.4)
    for workers in ("1", "2", "2"):
        assert _run(ssd, tmp_path / f"w{workers}.csv", workers)[2] == reference
