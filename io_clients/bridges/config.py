"""The mapping file of the bridges: endpoints, and RTDB signal <-> endpoint field routes.

A YAML (or JSON: it is read by the same loader) file, validated with pydantic (frozen
models, unknown keys refused); every problem is reported at once, one line each, as
``FILE:LINE: element: what is wrong; what to do``. Two passes:

* ``load_mapping(path)`` reads the file and checks what the file alone decides (shapes,
  types, endpoint names, UDP layouts, DBC messages and signals);
* ``resolve(bench, catalog)`` checks it against a running system's catalog (signals
  exist, an ``in`` route targets a writable signal, rates are whole multiples of the
  base step, units agree) and gives the routes the runtime uses.

Values: ``physical = raw * scale + offset`` where ``raw`` is the endpoint's field and
``physical`` is in the route's ``unit``; the RTDB holds the signal's value, ``physical``
converted from ``unit`` to the signal's own unit by the project's units machinery
(orchestrator.units through orchestrator.api: ``unit: km/h`` into a signal in m/s
divides by 3.6; degC into K adds 273.15). Left out, ``unit`` is the signal's. An
unknown unit is a problem of the file; one of another dimension than the signal's a
problem against the system. A stale ``value`` is the signal's value, in its own unit.
"""
from __future__ import annotations

import os
import struct
from typing import Annotated, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator

from io_clients.bridges.errors import MappingError

__all__ = ["Bench", "Route", "load_mapping", "resolve", "Stale", "UdpEndpoint", "CanEndpoint", "ZenohEndpoint",
           "PSEUDO_SIGNALS"]

PSEUDO_SIGNALS = ("@tick", "@time")  # outputs only: the snapshot's tick and exact time
STRUCT_CODES = "bBhHiIlLqQefd?"
BYTE_ORDERS = {"little": "<", "big": ">", "network": "!", "native": "="}


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Stale(_Model):
    """What an input does when no packet came for ``timeout`` seconds (wall clock):
    hold its last value, write ``value`` once, or stop the run."""

    timeout: float = Field(gt=0)
    policy: Literal["hold", "default", "stop"] = "hold"
    value: float | int | bool | None = None


class UdpLayout(_Model):
    """A fixed binary datagram: ``fields`` in order, name -> struct code (b B h H i I l L
    q Q e f d ?), packed with ``byte_order`` and no padding."""

    byte_order: Literal["little", "big", "network", "native"] = "little"
    fields: dict[str, str]

    @field_validator("fields")
    @classmethod
    def _codes(cls, v):
        if not v:
            raise ValueError("give at least one field (name: struct code)")
        for name, code in v.items():
            if code not in tuple(STRUCT_CODES):
                raise ValueError(f"field '{name}': struct code {code!r} is not one of {' '.join(STRUCT_CODES)}")
        return v

    @property
    def format(self) -> str:
        return BYTE_ORDERS[self.byte_order] + "".join(self.fields.values())

    @property
    def size(self) -> int:
        return struct.calcsize(self.format)


class UdpEndpoint(_Model):
    """Datagrams in and out: ``receive`` packets arrive on ``bind`` (host:port, port 0: any
    free port, shown by `rtcosim io status`), ``send`` packets go to ``send_to`` at the
    rate of their routes."""

    type: Literal["udp"]
    bind: str | None = None
    send_to: str | None = None
    receive: UdpLayout | None = None
    send: UdpLayout | None = None
    queue: int = Field(default=256, ge=1)


class E2E(_Model):
    """End-to-end protection of one CAN message: the built-in ``counter`` (incremented per
    sent frame, modulo its signal's range) and ``crc`` (CRC-8 SAE J1850 over the payload
    with the CRC signal zeroed, then ``data_id``'s low byte), or a ``hook``
    "module:function" called as ``hook(message_name, data: bytes, sending: bool)``
    returning the bytes to send / to accept (None or an exception: a bad frame)."""

    counter: str | None = None
    crc: str | None = None
    data_id: int = 0
    hook: str | None = None


class CanEndpoint(_Model):
    """A CAN (FD) bus through python-can, frames encoded and decoded by ``dbc`` (relative
    to the mapping file) with cantools. Sent frames go out at their DBC cycle time, or at
    their routes' rate when the DBC has none."""

    type: Literal["can"]
    interface: str = "socketcan"
    channel: str
    dbc: str
    fd: bool = False
    bitrate: int | None = None
    e2e: dict[str, E2E] = {}
    queue: int = Field(default=1024, ge=1)


class ZenohEndpoint(_Model):
    """A zenoh session. Outputs are published under ``key_prefix``/<signal>, inputs are
    subscribed there (a route's ``field`` names another key), and a queryable answers
    ``key_prefix``/@catalog and ``key_prefix``/@values with JSON. The default session is a
    peer listening on 127.0.0.1 only, multicast scouting and shared memory off;
    ``config`` (zenoh's own json5 file, or ``--zenoh-config``) replaces it. With
    ``bundle`` (a key, e.g. "rtcosim/{system}/@outputs") the outputs of one rate go out
    together, one sample per send ``{"tick", "time", "values": {signal: value}}``, in
    place of one sample per signal (far cheaper for many signals)."""

    type: Literal["zenoh"]
    key_prefix: str = "rtcosim/{system}"
    config: str | None = None
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = ()
    queryable: bool = True
    bundle: str | None = None
    queue: int = Field(default=1024, ge=1)


Endpoint = Annotated[Union[UdpEndpoint, CanEndpoint, ZenohEndpoint], Field(discriminator="type")]


class MappingEntry(_Model):
    """One route: ``signal`` (RTDB name, or @tick/@time for outputs) <-> ``field`` of
    ``endpoint`` (UDP: a layout field; CAN: MESSAGE.SIGNAL of the DBC; zenoh: a key
    expression, default key_prefix/<signal>)."""

    signal: str
    endpoint: str
    field: str | None = None
    direction: Literal["in", "out"]
    rate: int | None = Field(default=None, ge=1)
    period: float | None = Field(default=None, gt=0)
    scale: float = 1.0
    offset: float = 0.0
    unit: str | None = None
    stale: Stale | None = None

    @field_validator("scale")
    @classmethod
    def _nonzero(cls, v):
        if v == 0:
            raise ValueError("scale must not be 0")
        return v


class Bench(_Model):
    version: Literal[1] = 1
    endpoints: dict[str, Endpoint]
    mappings: tuple[MappingEntry, ...]
    # where it came from (not part of the file)
    path: str = Field(default="", exclude=True)
    lines: dict = Field(default_factory=dict, exclude=True, repr=False)

    def line(self, *loc) -> str:
        """``FILE:LINE`` of the deepest element of ``loc`` the file has."""
        loc = tuple(loc)
        while loc and loc not in self.lines:
            loc = loc[:-1]
        return f"{self.path}:{self.lines.get(loc, 1)}"

    def here(self, base: str | None = None) -> str:
        return os.path.dirname(os.path.abspath(self.path)) if self.path else (base or os.getcwd())


# ---- reading the file, with line numbers ---------------------------------------------------------------
def _compose(text: str, path: str):
    """(plain data, {location tuple: line}) of a YAML/JSON text."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark else 1
        raise MappingError([f"{path}:{line}: not valid YAML/JSON ({getattr(exc, 'problem', None) or exc}); "
                            "fix the syntax"]) from None
    loader = yaml.SafeLoader("")
    lines: dict[tuple, int] = {}

    def conv(n, loc):
        lines.setdefault(loc, n.start_mark.line + 1)
        if isinstance(n, yaml.MappingNode):
            out = {}
            for k, v in n.value:
                key = loader.construct_object(k, deep=True)
                lines[loc + (key,)] = k.start_mark.line + 1
                out[key] = conv(v, loc + (key,))
            return out
        if isinstance(n, yaml.SequenceNode):
            return [conv(v, loc + (i,)) for i, v in enumerate(n.value)]
        return loader.construct_object(n, deep=True)

    return (conv(node, ()) if node is not None else None), lines


def _where(loc: tuple, data) -> tuple[tuple, str]:
    """A pydantic error location without the union tags: (data path, dotted text)."""
    path, cur = [], data
    for part in loc:
        if isinstance(cur, dict) and part in cur:
            path.append(part)
            cur = cur[part]
        elif isinstance(cur, list) and isinstance(part, int) and part < len(cur):
            path.append(part)
            cur = cur[part]
        elif isinstance(cur, dict) and part not in ("udp", "can", "zenoh") and not str(part).startswith("function"):
            path.append(part)  # a missing key: name it
            cur = None
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else str(p))
    return tuple(path), text or "(top)"
