"""The public face of the orchestrator: the one module a client (io_clients/: the CLI,
recorder, player, bridges, GUI, bench scripts) imports to load, check and run a system.

A client reaches a *running* system only through ``rtdb`` (attach, catalog, snapshots,
history, writes, run control); it loads and starts one only through this module (and
``orchestrator.errors``). Everything else under ``orchestrator`` is internal and may change
without notice (import-linter enforces this in CI, see .importlinter).

What it offers:

* systems: ``open_system`` (an SSP/SSD/OSP file, or a bare FMU as a one-component system, as plain data, temp folders removed on
  exit), ``read_description`` (an FMU's model description), ``load_plan`` (the system joined
  with its FMUs: what ``rtcosim info``/``validate`` print), ``catalog_of``, ``select_signals``;
* a system loaded once and run many times (sweeps, optimisers; re-instantiation of FMUs
  extracted once): ``LoadedSystem``;
* runs: ``run_system``, ``run_plan``, ``RunOptions``, ``RunResult``, ``Observer``,
  ``ScenarioCheck``; scenarios: ``load_scenario``; inputs from a CSV file (FMPy's
  convention, for ``rtcosim run Model.fmu --input``): ``read_input_csv``;
* building the bundled FMUs and SSP archives: ``build_tree``; a new SSP from FMUs: ``new_ssp``;
* units (``orchestrator.units``, the one units machinery): ``convert_between`` (the
  factor and offset between two unit names, UnitError otherwise), ``known_unit``;
* TeimOrbit/JSON data files: ``read_file``, ``write_file``, ``check_document``, ``quantity``,
  ``table_si``, ``json_schema_text``, ``write_json_schema``;
* output files (``orchestrator.outputs``: only over a regular file or nothing, atomically;
  links followed to a regular file): ``write_atomic``, ``AtomicOutput``, ``check_target``,
  ``check_distinct``, ``OutputError``; inputs that must be regular files: ``check_input_file``,
  ``read_input_bytes``; a run's outputs checked before it starts: ``check_run_outputs``;
* FMUs on another machine: ``serve_worker`` (``rtcosim worker``; the coordinator's side
  is ``RunOptions.remote`` and the SSP annotation's host);
* the machine: ``wakeup_lateness_ns`` (how late a paced sleep wakes, for ``rtcosim doctor``);
* the error tree (``RtcosimError`` and its subclasses).

The errors are imported at once; everything else on first use, so that importing this
module (and ``rtcosim --help``) stays fast.
"""
from __future__ import annotations

import os
from typing import TYPE_CHECKING

from orchestrator.errors import (BuildError, ConfigError, FmuCallError, FmuError, FmuLoadError, ObserverError,
                                 RtcosimError, RtdbError, RunErrors, SimulationError, ValidationError)

if TYPE_CHECKING:  # the names below, for type checkers and readers; loaded lazily at run time
    from orchestrator.dataaccess import json_schema_text, read_file, write_file
    from orchestrator.dataaccess.checks import check_document
    from orchestrator.dataaccess.units import quantity, table_si
    from orchestrator.engine.inputs import read_input_csv
    from orchestrator.engine.remote import serve_worker
    from orchestrator.engine.scenario import Expectation, Scenario, load_scenario
    from orchestrator.fmi.description import read_description
    from orchestrator.fmi.trace import check_trace_names
    from orchestrator.fmubuild import build_tree
    from orchestrator.outputs import (AtomicOutput, OutputError, check_distinct, check_input_file, check_target,
                                      read_input_bytes, write_atomic)
    from orchestrator.results import select_signals
    from orchestrator.reuse import LoadedSystem
    from orchestrator.run import (Observer, RunOptions, RunResult, ScenarioCheck, catalog_of, check_run_outputs,
                                  load_plan, run_plan, run_system)
    from orchestrator.ssp import open_system
    from orchestrator.ssp_new import NewSspReport, new_ssp
    from orchestrator.units import UnitError, convert_between, known_unit

_ERRORS = ["BuildError", "ConfigError", "FmuCallError", "FmuError", "FmuLoadError", "ObserverError", "RtcosimError",
           "RtdbError", "RunErrors", "SimulationError", "ValidationError"]

# name -> the internal module that defines it (imported on first use, see __getattr__)
_LAZY = {
    "Observer": "run", "RunOptions": "run", "RunResult": "run", "ScenarioCheck": "run", "catalog_of": "run",
    "load_plan": "run", "run_plan": "run", "run_system": "run",
    "load_scenario": "scenario", "Scenario": "scenario", "Expectation": "scenario",
    "read_input_csv": "inputs",
    "LoadedSystem": "reuse",
    "open_system": "ssp",
    "read_description": "description",
    "select_signals": "results",
    "build_tree": "fmubuild",
    "check_trace_names": "trace",
    "read_file": "dataaccess", "write_file": "dataaccess", "json_schema_text": "dataaccess",
    "check_document": "checks",
    "quantity": "units", "table_si": "units",
    "convert_between": "unitsbase", "known_unit": "unitsbase", "UnitError": "unitsbase",
    "OutputError": "outputs", "check_target": "outputs", "write_atomic": "outputs", "AtomicOutput": "outputs",
    "check_distinct": "outputs", "check_input_file": "outputs", "read_input_bytes": "outputs",
    "check_run_outputs": "run",
    "new_ssp": "writer", "NewSspReport": "writer",
    "serve_worker": "remote",
}

__all__ = _ERRORS + list(_LAZY) + ["write_json_schema", "evaluate_expectation", "expectation_passes",
                                   "wakeup_lateness_ns"]


def _module(key: str):
    # Plain import statements (not importlib with strings), so that import analysis
    # (import-linter) sees every module this door opens onto.
    if key == "run":
        from orchestrator import run as m
    elif key == "scenario":
        from orchestrator.engine import scenario as m
    elif key == "inputs":
        from orchestrator.engine import inputs as m
    elif key == "ssp":
        import orchestrator.ssp as m
    elif key == "description":
        from orchestrator.fmi import description as m
    elif key == "results":
        from orchestrator import results as m
    elif key == "fmubuild":
        from orchestrator import fmubuild as m
    elif key == "dataaccess":
        import orchestrator.dataaccess as m
    elif key == "trace":
        from orchestrator.fmi import trace as m
    elif key == "checks":
        from orchestrator.dataaccess import checks as m
    elif key == "units":
        from orchestrator.dataaccess import units as m
    elif key == "unitsbase":
        from orchestrator import units as m
    elif key == "outputs":
        from orchestrator import outputs as m
    elif key == "writer":
        from orchestrator import ssp_new as m
    elif key == "reuse":
        from orchestrator import reuse as m
    elif key == "remote":
        from orchestrator.engine import remote as m
    else:  # pragma: no cover - _LAZY names only the keys above
        raise KeyError(key)
    return m


def __getattr__(name: str):
    key = _LAZY.get(name)
    if key is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_module(key), name)
    globals()[name] = value  # once loaded, a plain module attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def write_json_schema(path: str | os.PathLike) -> None:
    """Write the JSON Schema of the data-file document model to ``path`` (atomically)."""
    from orchestrator import dataaccess

    dataaccess._atomic_write(path, dataaccess.json_schema_text().encode("utf-8"))


def evaluate_expectation(expectation, times, values) -> float:
    """The statistic a scenario expectation names (min, max, final, ...) over (times, values)."""
    from orchestrator.engine import scenario

    return scenario.evaluate(expectation, times, values)


def expectation_passes(expectation, value: float) -> bool:
    """Whether ``value`` lies within the expectation's bounds."""
    from orchestrator.engine import scenario

    return scenario.passes(expectation, value)


def wakeup_lateness_ns(sleep_ns: int, *, samples: int = 60, permilles=(500, 990)) -> list[int]:
    """How late this thread wakes from absolute ``sleep_ns`` sleeps on CLOCK_MONOTONIC
    (timer slack 1 ns, as the paced loop sleeps): the given percentiles (permille each) of
    one series of ``samples`` overshoots, in ns (-1 each when they cannot be measured).
    ``rtcosim doctor`` and benchmarks/wakeup.py report it; the paced loop adapts its spin
    margin to the same measure (engine/spin_adapt.h)."""
    from orchestrator.engine.loop import wakeup_percentiles_ns

    return wakeup_percentiles_ns(sleep_ns, permilles, samples=samples)
