"""Step costs remembered from earlier runs, for balancing components over workers.

On a HIL bench an FMU may drive hardware, so rtcosim never steps a supplier FMU outside
the run unless the user asks (``--balance measure``, :func:`workers.measure_step_costs`).
By default (``--balance auto``) the workers are balanced by the mean step cost each
component had in the previous run of the same FMU at the same communication step, and by
rate alone when no run is remembered for every component.

The memory is one small JSON file (``$RTCOSIM_CACHE/step-costs.json``, default
``~/.cache/rtcosim``), keyed by the FMU's sha256 and its step size in nanoseconds, written
atomically after each run, holding at most :data:`MAX_ENTRIES` entries (oldest dropped).
A missing, unreadable or corrupted file is an empty memory, never an error.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from orchestrator.catalog import sha256_file

__all__ = ["BALANCE_MODES", "remembered_costs", "remember_costs", "costs_file"]

BALANCE_MODES = ("auto", "rate", "measure")
MAX_ENTRIES = 500


def costs_file() -> Path:
    base = os.environ.get("RTCOSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "rtcosim")
    return Path(base) / "step-costs.json"


def _keys(plan) -> dict[str, str]:
    """component name -> memory key (FMU sha256 : step in ns); components without a file are left out."""
    out = {}
    for c in plan.components:
        digest = sha256_file(c.fmu)
        if digest:
            out[c.name] = f"{digest}:{round(c.rate * plan.base_step * 1e9)}"
    return out


def _load() -> dict:
    try:
        data = json.loads(costs_file().read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict):
        return {}
    return {k: v for k, v in data.items()
            if isinstance(v, dict) and isinstance(v.get("ns"), (int, float)) and v["ns"] > 0}


def remembered_costs(plan) -> dict[str, float]:
    """Mean step cost (ns) of every component from the previous runs, or {} unless every
    component of ``plan`` has one (a partial set would mix costs and guesses)."""
    keys = _keys(plan)
    memory = _load()
    if len(keys) != len(plan.components) or not all(k in memory for k in keys.values()):
        return {}
    return {name: float(memory[key]["ns"]) for name, key in keys.items()}


def remember_costs(plan, stats_rows) -> None:
    """Remember each component's mean step cost of the run that just ended (stats_rows: the
    RTDB's statistics rows, tick first). Best effort: a failure to write is ignored."""
    from orchestrator.outputs import OutputError, write_atomic

    keys = _keys(plan)
    memory = _load()
    now = time.time()
    changed = False
    for comp, row in zip(plan.components, stats_rows[1:]):
        count = int(row["count"])
        if comp.name in keys and count > 0:
            memory[keys[comp.name]] = {"ns": int(row["sum"]) / count, "at": now}
            changed = True
    if not changed:
        return
    if len(memory) > MAX_ENTRIES:
        memory = dict(sorted(memory.items(), key=lambda kv: kv[1].get("at", 0))[-MAX_ENTRIES:])
    path = costs_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps(memory, sort_keys=True), what="step-cost memory")
    except (OSError, OutputError):
        pass
