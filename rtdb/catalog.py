"""The catalog of a running system: what a client needs to find and interpret every
signal, as plain frozen data.

The run writes it once, as JSON, into the database (``Catalog.to_json``); every client
reads it back (``Catalog.from_json``) and never needs the system file or the FMUs to
make sense of what it sees. ``SignalInfo`` says where a signal lives in the stores
(``store``: 0 float64, 1 int64, 2 String, which takes rtdb.codec.STR_WORDS words of the
int64 store from ``slot`` on; ``slot``: its index)
and what it is; ``ComponentInfo`` carries the FMU provenance a recorder or a GUI shows
(GUID, hash, rate, worker).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields

from rtdb.codec import STORE_F64, STORE_I64, STORE_STR, tick_time
from rtdb.errors import RtdbError

__all__ = ["SignalInfo", "ComponentInfo", "Catalog", "Event", "STORE_F64", "STORE_I64", "STORE_STR"]


@dataclass(frozen=True)
class SignalInfo:
    """One signal: ``name`` is dotted (``component.variable``; a system connector by its
    bare name); ``type`` the FMI type name (Real/Float64, Integer/Int32, Boolean, ...);
    ``driven_by`` the signal a connection feeds it from (None: nothing drives it)."""

    name: str
    type: str
    unit: str | None
    causality: str
    owner: str
    store: int
    slot: int
    variability: str = ""
    description: str = ""
    driven_by: str | None = None

    @property
    def published(self) -> bool:
        """Whether its value is in the snapshots and history (every store of this version)."""
        return self.store in (STORE_F64, STORE_I64, STORE_STR)

    @property
    def component(self) -> str:
        return self.owner

    def write_refusal(self) -> str | None:
        """Why a plain write to this signal cannot work (None when it can): a write holds
        only where nothing else sets the value each step. (Whether the database carries
        the signal at all is ``published``; clients of the database check that first.)"""
        name, causality, variability = self.name, self.causality, self.variability
        if causality == "system_input" or (causality == "input" and not self.driven_by):
            return None
        if causality in ("parameter", "structuralParameter") and variability == "tunable":
            return None
        if causality == "input":
            return f"'{name}': it is driven by '{self.driven_by}'; use override to force it"
        if causality in ("parameter", "structuralParameter"):
            return f"'{name}': it is a {variability or 'fixed'} parameter; set it before the run (--param)"
        article = "an" if causality[:1] in "aeiou" else "a"
        return f"'{name}': it is {article} {causality}; use override to force it"


@dataclass(frozen=True)
class ComponentInfo:
    """One component (FMU instance) of the system."""

    name: str
    rate: int
    fmu: str = ""
    fmi_version: str = ""
    guid: str = ""
    model_name: str = ""
    model_identifier: str = ""
    generation_tool: str = ""
    sha256: str | None = None
    worker: int | None = None


@dataclass(frozen=True)
class Event:
    """Something applied at a tick boundary and logged with its tick: a client write,
    override or release (``name``, ``value``), or a run-control command (``kind`` pause,
    resume, step, stop, rtf; ``name`` is None, ``value`` its argument)."""

    tick: int
    name: str | None
    value: object
    kind: str


@dataclass(frozen=True)
class Catalog:
    """Everything fixed about a running system. Times: tick n is at ``time_of(n)``;
    ``n_end`` is the stop tick (None: the run goes on until stopped)."""

    system: str
    base_step: float
    start_time: float = 0.0
    stop_time: float | None = None
    n_end: int | None = None
    file: str = ""
    file_sha256: str | None = None
    ssp_version: str = ""
    components: tuple[ComponentInfo, ...] = ()
    signals: tuple[SignalInfo, ...] = ()
    notes: tuple[str, ...] = ()
    _by_name: dict = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "_by_name", {s.name: s for s in self.signals})

    # -- look-ups ----------------------------------------------------------------------
    def signal(self, name: str) -> SignalInfo:
        try:
            return self._by_name[name]
        except KeyError:
            raise RtdbError(f"system '{self.system}' has no signal '{name}'; `rtcosim signals` lists them") from None

    def has(self, name: str) -> bool:
        return name in self._by_name

    def component(self, name: str) -> ComponentInfo:
        for c in self.components:
            if c.name == name:
                return c
        raise RtdbError(f"system '{self.system}' has no component '{name}'")

    @property
    def component_names(self) -> list[str]:
        return [c.name for c in self.components]

    @property
    def rates(self) -> dict[str, int]:
        return {c.name: c.rate for c in self.components}

    @property
    def published(self) -> list[SignalInfo]:
        return [s for s in self.signals if s.published]

    def time_of(self, n: int) -> float:
        """t0 + n*h without float noise (see rtdb.codec.tick_time)."""
        return tick_time(self.start_time, self.base_step, n)

    # -- JSON (the form stored in the database) -----------------------------------------
    def to_json(self) -> bytes:
        data = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}
        data["components"] = [asdict(c) for c in self.components]
        data["signals"] = [asdict(s) for s in self.signals]
        data["notes"] = list(self.notes)
        return json.dumps(data, separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, blob: bytes | str, *, where: str = "catalog") -> "Catalog":
        try:
            data = json.loads(blob)
            comps = tuple(ComponentInfo(**c) for c in data.pop("components", ()))
            sigs = tuple(SignalInfo(**s) for s in data.pop("signals", ()))
            notes = tuple(data.pop("notes", ()))
            known = {f.name for f in fields(cls)}
            return cls(components=comps, signals=sigs, notes=notes, **{k: v for k, v in data.items() if k in known})
        except (ValueError, TypeError) as exc:
            raise RtdbError(f"{where}: the catalog is unreadable ({exc}); the run that wrote it is of another "
                            "rtcosim version or the file is damaged") from None
