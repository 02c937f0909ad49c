"""The signal table: every FMU input, output and parameter and the root system's
connectors, each given a store (Float64, Int64 or String) and the next slot in it. A
String's value takes rtdb.codec.STR_WORDS words of the int64 store (from its slot on),
so every store the engine, the RTDB and the observers copy carries it.

Call order (from ``build_plan``):

    table = SignalTable()
    comp_vars = table.add_components(system, descriptions)    # FMU variables, in FMU order
    root = table.add_root_connectors(system, problems)        # then the system's connectors
    ...                                                       # connections and parameters read it
    signals = table.with_root_starts(root_values)             # the frozen tuple for the plan

Slots are handed out in that order, so the layout depends only on the system and its
FMUs. The table is the one mutable piece while planning; the plan keeps only the tuple.
"""
from __future__ import annotations

from orchestrator.fmi.description import STORE_F64, STORE_I64, STORE_STR, FmuDescription, Variable, ssp_kind
from orchestrator.plan.model import Signal
from orchestrator.ssp.model import Connector, SystemStructure
from rtdb.codec import STR_WORDS

__all__ = ["SignalTable"]

_SIGNAL_CAUSALITIES = ("input", "output", "parameter", "calculatedParameter", "structuralParameter")
_ROOT_TYPES = {"Real": ("Float64", STORE_F64), "Integer": ("Int64", STORE_I64), "Boolean": ("Boolean", STORE_I64),
               "Enumeration": ("Enumeration", STORE_I64), "String": ("String", STORE_STR)}


class SignalTable:
    def __init__(self):
        self.signals: list[Signal] = []
        self.by_name: dict[str, Signal] = {}
        self.counters = [0, 0, 0]  # next f64 slot, next i64 slot, number of Strings

    def add(self, name: str, store: int, **kw) -> Signal:
        if store == STORE_STR:  # its words in the int64 store
            sig = Signal(name=name, store=store, slot=self.counters[STORE_I64], **kw)
            self.counters[STORE_I64] += STR_WORDS
            self.counters[STORE_STR] += 1
        else:
            sig = Signal(name=name, store=store, slot=self.counters[store], **kw)
            self.counters[store] += 1
        self.signals.append(sig)
        self.by_name[name] = sig
        return sig

    def add_components(self, system: SystemStructure,
                       descriptions: dict[str, FmuDescription]) -> dict[str, dict[str, Variable]]:
        """Each described component's scalar inputs, outputs and parameters; returns
        {component: {variable name: Variable}} (components without a description left out)."""
        comp_vars: dict[str, dict[str, Variable]] = {}
        for comp in system.components:
            d = descriptions.get(comp.name)
            if d is None:
                continue
            comp_vars[comp.name] = d.by_name()
            for v in d.variables:
                if v.causality in _SIGNAL_CAUSALITIES and not v.is_array:
                    self.add(f"{comp.name}.{v.name}", v.store, type=v.type, unit=v.unit, causality=v.causality,
                             owner=comp.name, variability=v.variability, description=v.description, start=v.start)
        return comp_vars

    @staticmethod
    def check_component_connectors(system: SystemStructure, descriptions: dict[str, FmuDescription],
                                   problems: list[str]) -> None:
        """Each component connector the SSD declares with a type must agree with the FMU's
        variable of that name (SSP 1.0/2.0: the connector mirrors the variable): a type that
        contradicts it is a problem, as is a declared input or output the FMU lacks."""
        for comp in system.components:
            d = descriptions.get(comp.name)
            if d is None:
                continue
            by_name = d.by_name()
            for k in comp.connectors:
                var = by_name.get(k.name)
                where = k.where or comp.where or system.file
                if var is None:
                    if k.kind in ("input", "output"):
                        problems.append(f"{where}: ssd:Connector '{comp.name}.{k.name}': the FMU "
                                        f"({d.model_identifier}) has no variable '{k.name}'; correct the "
                                        "connector's name or remove it")
                    continue
                if k.type is not None and k.type != "Binary" and ssp_kind(var.type) != k.type:
                    problems.append(f"{where}: ssd:Connector '{comp.name}.{k.name}' is declared {k.type}, but the "
                                    f"FMU's variable '{k.name}' is {var.type}; declare it "
                                    f"ssc:{ssp_kind(var.type)} (or fix the FMU)")

    def add_root_connectors(self, system: SystemStructure, problems: list[str]) -> dict[str, Connector]:
        """The root system's connectors as signals (bare names); returns {name: Connector}."""
        root: dict[str, Connector] = {}
        for c in system.connectors:
            root[c.name] = c
            ctype, store = _ROOT_TYPES.get(c.type or "Real", ("Float64", STORE_F64))
            kind = "system_output" if c.kind == "output" else "system_input"
            if c.name in self.by_name:
                problems.append(f"{c.where or system.file}: system connector '{c.name}' clashes with a signal of "
                                "that name")
                continue
            self.add(c.name, store, type=ctype, unit=c.unit, causality=kind, owner="")
        return root

    def with_root_starts(self, root_values: dict[str, object]) -> tuple[Signal, ...]:
        """The table as the plan keeps it: root inputs carry their start value."""
        return tuple(Signal(**{**s.__dict__, "start": root_values[s.name]})
                     if s.owner == "" and s.name in root_values else s for s in self.signals)
