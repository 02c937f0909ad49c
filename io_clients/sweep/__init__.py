"""Parameter sweeps and designs of experiments on Dask (``rtcosim sweep``, and from Python).

    from io_clients.sweep import Sweep, linspace, span

    table = Sweep("ssp_configs/vehicle.ssp",
                  params={"chassis.m_sprung": linspace(1200, 1800, 7), "brake.pad_mu_f": (0.35, 0.45)},
                  metrics={"v_end": "final(vx)"}, stop_time=20).run(out="results.parquet")

* sweep.py: :class:`Sweep` (the design, the checks at load time, the Dask run, the table);
  ``write_table`` (Parquet or CSV, atomically).
* design.py: ``--param`` parsing; grid, list, Latin hypercube (scipy.stats.qmc).
* metrics.py: the metric expressions (``max(vx)``, ``final(x)``, ``at(x, 2.0)``, ...), parsed
  with ``ast`` against a whitelist, never evaluated as Python.
* runner.py: :class:`Runner`, one loaded system run variant after variant in one process
  (what each Dask worker keeps, and what an optimiser calls per evaluation).
"""
from io_clients.sweep.design import ParamSpec, linspace, span, values
from io_clients.sweep.metrics import Metric, parse_metric
from io_clients.sweep.runner import RunSpec, Runner
from io_clients.sweep.sweep import Sweep, write_table

__all__ = ["Sweep", "Runner", "RunSpec", "ParamSpec", "Metric", "linspace", "span", "values", "parse_metric",
           "write_table"]
