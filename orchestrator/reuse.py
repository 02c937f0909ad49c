"""A system loaded once and run many times: a sweep's worker, an optimiser's objective.

    with LoadedSystem.open("ssp_configs/vehicle.ssp", stop_time=20.0) as system:   # once
        a = system.run({"chassis.m_sprung": "1300"})                                 # each variant
        b = system.run({"chassis.m_sprung": "1500"}, profiles=..., observers=[...])

What is paid once (``open``): reading the system description (an .ssp archive is
unpacked), reading every FMU's model description, extracting every FMU archive into a
private folder. What each ``run`` pays: the plan for that variant's parameters (built
from the descriptions already read: checked as for any run, so a bad value is a
ValidationError naming it), instantiating the FMUs from the extracted folders, the run
itself (``run_plan``, FMUs in this process, a private database), terminating and freeing
the instances.

Reuse is by re-instantiation, not ``fmi2Reset``/``fmi3Reset``: each run instantiates
fresh FMU instances from the shared library that was opened once (the dynamic loader
returns the same handle for the same path, so nothing is mapped again). A fresh instance
is exactly the FMU's initial state whatever the quality of its reset, and the engine's
start-up path stays the one every run takes. The cost of both is in benchmarks/sweep.py.

Ownership: a LoadedSystem owns its extracted folders; ``close()`` (safe twice) removes
them. One run at a time (the FMUs of a run live in this process).
"""
from __future__ import annotations

import dataclasses
import time

from orchestrator.errors import ConfigError

__all__ = ["LoadedSystem"]


class LoadedSystem:
    """See the module docstring. Build with :meth:`open`."""

    def __init__(self, path: str, system, descriptions: dict, extractions: list, *, stop_time, step, start_time,
                 load_seconds: float):
        self.path = path
        self.system = system
        self.descriptions = descriptions
        self._extractions = extractions
        self._defaults = {"stop_time": stop_time, "step": step, "start_time": start_time}
        self.load_seconds = load_seconds  # what open() took: what a run without reuse pays every time
        self.runs = 0
        self._closed = False

    @classmethod
    def open(cls, path: str, *, stop_time: float | None = None, step: float | None = None,
             start_time: float | None = None) -> "LoadedSystem":
        """Load ``path`` (.ssp, .ssd, OspSystemStructure.xml, a bare .fmu) once; raises
        ValidationError listing every problem of the description, FmuLoadError for an FMU."""
        from orchestrator.fmi.description import read_description
        from orchestrator.fmi.slave import _Extraction
        from orchestrator.ssp import load_system

        t0 = time.perf_counter()
        system = load_system(path)
        extractions, folder_of, descriptions = [], {}, {}
        try:
            for comp in system.components:
                if comp.source not in folder_of:
                    ext = _Extraction(comp.source)
                    extractions.append(ext)
                    folder_of[comp.source] = ext.dir
            components = tuple(dataclasses.replace(c, source=folder_of[c.source]) for c in system.components)
            system = dataclasses.replace(system, components=components)
            for comp in system.components:
                descriptions[comp.name] = read_description(comp.source)
        except BaseException:
            for ext in extractions:
                ext.remove()
            raise
        loaded = cls(str(path), system, descriptions, extractions, stop_time=stop_time, step=step,
                     start_time=start_time, load_seconds=0.0)
        loaded.plan({})  # the description with its own values must plan: its problems surface here, once
        loaded.load_seconds = time.perf_counter() - t0
        return loaded

    def plan(self, params: dict | None = None, *, stop_time: float | None = None):
        """The SystemPlan of one variant: ``params`` (dotted name -> text or number) over the
        description's values. Raises ValidationError naming every bad name or value."""
        from orchestrator.plan import build_plan

        if self._closed:
            raise ConfigError(f"{self.path}: this loaded system was closed; open it again")
        options = dict(self._defaults)
        if stop_time is not None:
            options["stop_time"] = stop_time
        return build_plan(self.system, params=dict(params or {}), descriptions=self.descriptions, **options)

    def run(self, params: dict | None = None, *, stop_time: float | None = None, profiles=(), observers=()):
        """One run with ``params``: a fresh instance of every FMU, stepped in this process.
        ``profiles`` as RunOptions.profiles (signal name, tick positions, values, hold);
        ``observers`` as for run_plan. Returns the RunResult; raises what run_plan raises."""
        from orchestrator.run import RunOptions, run_plan

        plan = self.plan(params, stop_time=stop_time)
        self.runs += 1
        options = RunOptions(workers=0, rtdb=False, profiles=tuple(profiles))
        return run_plan(plan, options, observers=list(observers))

    def close(self) -> None:
        """Remove the extracted FMUs. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        for ext in self._extractions:
            ext.remove()
        self._extractions = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
