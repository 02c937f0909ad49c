"""The project's own test FMUs (tests/fmus) behave as documented.

Checked with fmpy alone (its validation, its master ``simulate_fmu`` and its FMU2Slave /
FMU3Slave wrappers), never with rtcosim's engine, so an engine test that uses these FMUs
can trust them. Expected values are calculated by hand in each test.
"""
from __future__ import annotations

import ctypes
import math
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2LastSuccessfulTime, fmi2Terminated)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

FMI2_NAMES = ["Gain", "Integrator", "Counter", "Feedthrough", "Faulty", "FixedStep", "Loop", "TireParams", "Latch", "Repeat",
              "MassSpring"]
FMI3_NAMES = ["Gain3", "Integrator3", "Feedthrough3", "Faulty3", "FixedStep3", "TableParams3", "Latch3", "Substep3"]
ME_NAMES = ["BouncingBall", "VanDerPol", "TimeEvent", "BouncingBall3", "TimeEvent3"]  # Model Exchange only
#   (FMI 2.0; the *3 ones FMI 3.0), run in tests/test_model_exchange.py
ALL_NAMES = FMI2_NAMES + FMI3_NAMES

OK, WARNING, DISCARD, ERROR, FATAL = range(5)


# ---------------------------------------------------------------------------- helpers

@pytest.fixture(scope="session")
def unpacked(test_fmus, tmp_path_factory):
    """{name: (model description, extracted folder)} for every test FMU."""
    root = tmp_path_factory.mktemp("unpacked-test-fmus")
    return {name: (read_model_description(str(path)), extract(str(path), unzipdir=str(root / name)))
            for name, path in test_fmus.items()}


# fmpy formats FMI 2 log messages in a native proxy that forwards to ONE process-wide
# Python logger: the last one registered with addLoggerProxy (simulate_fmu(logger=...)
# registers its own, which dies with the call). So every FMI 2 instance here logs through
# one immortal dispatcher, told apart by componentEnvironment, and it is re-registered
# after each simulate_fmu(logger=...).
_SINKS: dict[int, list] = {}


def _dispatch(env, inst, status, category, message):
    sink = _SINKS.get(env or 0)
    if sink is not None:
        sink.append((status, category.decode(), message.decode()))


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def _callbacks(env: int) -> fmi2CallbackFunctions:
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = env
    addLoggerProxy(ctypes.byref(cb))  # makes _LOGGER the process-wide target again
    return cb


_KEEP = _callbacks(0)  # from now on fmpy's default callbacks forward to _dispatch too


def simulate(path, **kwargs):
    """fmpy.simulate_fmu, leaving fmpy's logger proxy pointing at a live function."""
    try:
        return simulate_fmu(str(path), **kwargs)
    finally:
        if "logger" in kwargs:
            _callbacks(0)


class Opened:
    """An instantiated slave plus the log messages it sent; frees itself at teardown."""

    _next_env = 1

    def __init__(self, md, unzipdir, name, logging_on=False):
        self.md = md
        self.messages: list[tuple[int, str, str]] = []  # (status, category, message)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        kwargs = dict(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        if md.fmiVersion == "2.0":
            self.env = Opened._next_env
            Opened._next_env += 1
            _SINKS[self.env] = self.messages
            self._callbacks = _callbacks(self.env)
            self.fmu = FMU2Slave(**kwargs)
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        else:
            def log_message(env, status, category, message):
                self.messages.append((status, category.decode(), message.decode()))

            self.fmu = FMU3Slave(**kwargs)
            self.fmu.instantiate(loggingOn=logging_on, logMessage=log_message)
        self.freed = False

    def start(self, start_time=0.0, stop_time=None, before_init=None):
        if self.md.fmiVersion == "2.0":
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
            if before_init:
                before_init()
            self.fmu.enterInitializationMode()
        else:
            if before_init:
                before_init()
            self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
        self.fmu.exitInitializationMode()

    def get(self, name):
        """The value; for an FMI 3 array the list of its elements (row-major)."""
        v = next(v for v in self.md.modelVariables if v.name == name)
        if v.dimensions:
            return getattr(self.fmu, "get" + v.type)([v.valueReference], nValues=math.prod(v.shape))
        value = getattr(self.fmu, "get" + v.type)([v.valueReference])[0]
        return value.decode("utf-8") if isinstance(value, bytes) else value  # fmpy's FMI 2 getString

    def set(self, name, value):
        """Set a scalar, or an FMI 3 array from a list of all its elements."""
        v = next(v for v in self.md.modelVariables if v.name == name)
        getattr(self.fmu, "set" + v.type)([v.valueReference], list(value) if v.dimensions else [value])

    def step(self, t, h):
        return self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    # FMU state, by fmpy's names of the FMI 2 (get/set/freeFMUstate) or FMI 3 (...FMUState) call
    def _state_call(self, fmi2_name, fmi3_name, *args):
        return getattr(self.fmu, fmi2_name if self.md.fmiVersion == "2.0" else fmi3_name)(*args)

    def get_state(self):
        return self._state_call("getFMUstate", "getFMUState")

    def set_state(self, state):
        self._state_call("setFMUstate", "setFMUState", state)

    def free_state(self, state):
        self._state_call("freeFMUstate", "freeFMUState", state)

    def serialize_state(self, state) -> bytes:
        return self._state_call("serializeFMUstate", "serializeFMUState", state)

    def deserialize_state(self, blob):
        return self._state_call("deSerializeFMUstate", "deserializeFMUState", blob)

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.freeInstance()
            if self.md.fmiVersion == "2.0":
                _SINKS.pop(self.env, None)


@pytest.fixture
def open_fmu(unpacked):
    opened = []

    def _open(name, instance="inst", logging_on=False):
        md, unzipdir = unpacked[name]
        o = Opened(md, unzipdir, instance, logging_on)
        opened.append(o)
        return o

    yield _open
    for o in reversed(opened):
        o.free()


def parse_start(v):
    if v.dimensions:  # an FMI 3 array: its elements, whitespace-separated
        return [_parse_scalar(v.type, x) for x in v.start.split()]
    return _parse_scalar(v.type, v.start)


def _parse_scalar(vtype, text):
    if vtype in ("Real", "Float64", "Float32"):
        return float(np.float32(text)) if vtype == "Float32" else float(text)
    if vtype == "Boolean":
        return text in ("true", "1")
    if vtype == "String":
        return text
    return int(text)


# ---------------------------------------------------------------------------- all FMUs

def test_every_test_fmu_is_built(test_fmus):
    assert sorted(test_fmus) == sorted(ALL_NAMES + ME_NAMES)
    for name, path in test_fmus.items():
        assert path.name == f"{name}.fmu" and path.stat().st_size > 0


@pytest.mark.parametrize("name", ALL_NAMES + ME_NAMES)
def test_fmpy_validation_finds_no_problem(test_fmus, name):
    assert validate_fmu(str(test_fmus[name])) == []
    md = read_model_description(str(test_fmus[name]))
    assert md.fmiVersion == ("3.0" if name in FMI3_NAMES or name.endswith("3") else "2.0")
    if name in ME_NAMES:  # Model Exchange only
        assert md.coSimulation is None and md.modelExchange.modelIdentifier == name
        return
    assert md.coSimulation.modelIdentifier == name
    assert md.coSimulation.canGetAndSetFMUstate


@pytest.mark.parametrize("name", ALL_NAMES)
def test_values_after_instantiation_are_the_declared_start_values(open_fmu, name):
    o = open_fmu(name)
    for v in o.md.modelVariables:
        value = o.get(v.name)  # also checks that the FMU agrees on every VR's type
        if v.start is not None:
            assert value == parse_start(v), v.name
    # a type mismatch is refused, not misread
    t = o.md.modelVariables[0]
    assert t.name == "time" and t.causality == "independent" and t.valueReference == 0
    with pytest.raises(FMICallException):
        o.fmu.getInteger([0]) if name in FMI2_NAMES else o.fmu.getInt32([0])
    # a value reference out of range is refused
    with pytest.raises(FMICallException):
        o.fmu.getReal([999]) if name in FMI2_NAMES else o.fmu.getFloat64([999])


@pytest.mark.parametrize("name", ["Gain", "Gain3"])
def test_wrong_guid_fails_instantiation(unpacked, name):
    md, unzipdir = unpacked[name]
    cls = FMU2Slave if name == "Gain" else FMU3Slave
    fmu = cls(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipdir,
              modelIdentifier=name, instanceName="bad")
    with pytest.raises(Exception, match="instantiate"):
        if name == "Gain":
            fmu.instantiate(callbacks=None)
        else:
            fmu.instantiate(logMessage=lambda *a: None)
    fmu.freeLibrary()


# ---------------------------------------------------------------------------- Gain, Loop

@pytest.mark.parametrize("name", ["Gain", "Gain3"])
def test_gain_output_is_k_times_input(test_fmus, name):
    r = simulate(test_fmus[name], start_values={"u": 1.5, "k": 4.0}, stop_time=1.0, output_interval=0.1)
    assert np.all(r["y"] == 6.0)


@pytest.mark.parametrize("name", ["Gain", "Gain3"])
def test_gain_is_direct_feedthrough_and_k_is_tunable(open_fmu, name):
    o = open_fmu(name)
    o.start()
    assert o.get("y") == 0.0  # k=2, u=0
    o.set("u", 3.0)
    assert o.get("y") == 6.0  # without a step
    o.step(0.0, 0.5)
    o.set("k", -1.0)
    assert o.get("y") == -3.0
    with pytest.raises(FMICallException):
        o.set("y", 1.0)  # outputs cannot be set


def test_loop_ring_settles_at_two_and_diverges_with_a_one(open_fmu):
    a, b = open_fmu("Loop", "a"), open_fmu("Loop", "b")
    a.start(), b.start()
    assert a.get("y") == 1.0  # 0.5 * 0 + 1
    for _ in range(60):  # Gauss-Seidel around the ring: error halves each pass
        b.set("u", a.get("y"))
        a.set("u", b.get("y"))
    assert a.get("y") == pytest.approx(2.0, abs=1e-12)
    assert b.get("y") == pytest.approx(2.0, abs=1e-12)
    a.set("a", 1.0), b.set("a", 1.0)
    seen = []
    for _ in range(5):
        b.set("u", a.get("y"))
        a.set("u", b.get("y"))
        seen.append(a.get("y"))
    assert np.diff(seen) == pytest.approx([2.0] * 4)  # y = u + 1 twice per pass: no fixed point


# ---------------------------------------------------------------------------- Integrator

@pytest.mark.parametrize("name", ["Integrator", "Integrator3"])
def test_integrator_with_constant_input(test_fmus, name):
    r = simulate(test_fmus[name], start_values={"u": 2.0}, stop_time=1.0, output_interval=0.1)
    assert r["time"][-1] == pytest.approx(1.0)
    assert r["x"] == pytest.approx(2.0 * r["time"], abs=1e-12)
    assert r["x"][-1] == pytest.approx(2.0, abs=1e-12)
    r = simulate(test_fmus[name], start_values={"u": -0.5, "x0": 1.0}, start_time=1.0, stop_time=3.0,
                     output_interval=0.25)
    assert r["x"][0] == 1.0
    assert r["x"][-1] == pytest.approx(0.0, abs=1e-12)  # 1 - 0.5 * 2


@pytest.mark.parametrize("name", ["Integrator", "Integrator3"])
def test_integrator_holds_the_input_over_a_step_and_x0_is_fixed(open_fmu, name):
    o = open_fmu(name)
    o.set("x0", 10.0)
    o.start()
    assert o.get("x") == 10.0
    o.set("u", 4.0)
    o.step(0.0, 0.25)
    assert o.get("x") == 11.0  # exact: 4 * 0.25
    with pytest.raises(FMICallException):
        o.set("x0", 0.0)  # fixed: not after initialization


@pytest.mark.parametrize("name", ["Integrator", "Integrator3"])
def test_integrator_fmu_state_restore_and_serialization(open_fmu, name):
    o = open_fmu(name)
    o.start()
    o.set("u", 1.0)
    o.step(0.0, 0.5)
    state = o.get_state()
    o.step(0.5, 0.5)
    assert o.get("x") == 1.0
    blob = o.serialize_state(state)
    o.set_state(state)
    o.free_state(state)
    assert o.get("x") == 0.5 and o.get("time") == 0.5
    o.step(0.5, 0.25)  # time was restored: the step from 0.5 is accepted
    assert o.get("x") == 0.75
    restored = o.deserialize_state(blob)
    o.set_state(restored)
    o.free_state(restored)
    assert o.get("x") == 0.5 and o.get("time") == 0.5


@pytest.mark.parametrize("name", ["Integrator", "Integrator3"])
def test_step_from_the_wrong_time_is_refused(open_fmu, name):
    o = open_fmu(name)
    o.start()
    o.step(0.0, 0.1)
    with pytest.raises(FMICallException) as exc:
        o.step(0.3, 0.1)  # the FMU is at 0.1
    assert exc.value.status == ERROR
    assert any("currentCommunicationPoint" in m for _, _, m in o.messages)


@pytest.mark.parametrize("name", ["Integrator", "Integrator3"])
def test_reset_returns_to_the_start_values(open_fmu, name):
    o = open_fmu(name)
    o.set("x0", 3.0)
    o.start()
    o.set("u", 1.0)
    o.step(0.0, 1.0)
    o.fmu.terminate()
    assert o.get("x") == 4.0
    o.fmu.reset()
    assert o.get("x0") == 0.0 and o.get("u") == 0.0
    o.start()
    o.step(0.0, 1.0)
    assert o.get("x") == 0.0


# ---------------------------------------------------------------------------- Counter

def test_counter_counts_steps(test_fmus):
    r = simulate(test_fmus["Counter"], stop_time=1.0, output_interval=0.1)
    assert list(r["count"]) == list(range(11))
    assert r["t_end"][0] == 0.0 and r["t_end"][-1] == pytest.approx(1.0)
    assert np.all(r["ramp"] == r["t_end"])  # slope 1


def test_counter_start_slope_and_start_time(test_fmus):
    r = simulate(test_fmus["Counter"], start_values={"start": 5, "slope": 2.0},
                     start_time=1.0, stop_time=2.0, output_interval=0.1)
    assert r["count"][0] == 5 and r["count"][-1] == 15
    assert r["t_end"][0] == 1.0  # the experiment's start time before the first step
    assert r["t_end"] == pytest.approx(r["time"], abs=1e-12)
    assert r["ramp"] == pytest.approx(2.0 * r["time"], abs=1e-12)


def test_counter_t_end_is_the_end_of_the_last_step(open_fmu):
    o = open_fmu("Counter")
    o.start(start_time=0.5)
    assert (o.get("count"), o.get("t_end"), o.get("ramp")) == (0, 0.5, 0.5)
    o.step(0.5, 0.25)
    o.step(0.75, 1.0)
    assert (o.get("count"), o.get("t_end"), o.get("ramp")) == (2, 1.75, 1.75)


# ---------------------------------------------------------------------------- Feedthrough

def test_feedthrough_round_trips_every_fmi2_type(open_fmu):
    o = open_fmu("Feedthrough")
    o.set("real_param", -2.25)
    o.set("int_param", -2147483648)
    o.set("bool_param", False)
    o.set("string_param", "Grüße ✓")
    o.start()
    assert (o.get("real_param_out"), o.get("int_param_out"), o.get("bool_param_out")) == (-2.25, -2147483648, 0)
    assert o.get("string_param_out") == "Grüße ✓"
    for real, integer, boolean, string in [(1e-310, 2147483647, True, "a"), (-1.7976931348623157e308, -1, False, ""),
                                           (math.inf, 0, True, "x" * 10000)]:
        o.set("Real_in", real), o.set("Integer_in", integer), o.set("Boolean_in", boolean), o.set("String_in", string)
        assert o.get("Real_out") == real
        assert o.get("Integer_out") == integer
        assert bool(o.get("Boolean_out")) is boolean
        assert o.get("String_out") == string
    o.step(0.0, 0.1)
    assert o.get("String_out") == "x" * 10000
    o.set("real_param", 4.5)  # tunable
    assert o.get("real_param_out") == 4.5


def test_feedthrough_copies_strings_into_its_own_memory(open_fmu):
    o = open_fmu("Feedthrough")
    o.start()
    buf = ctypes.create_string_buffer(b"original")
    vr = (ctypes.c_uint * 1)(o.vr["String_in"])
    o.fmu.fmi2SetString(o.fmu.component, vr, 1, ctypes.cast(ctypes.pointer(ctypes.c_char_p(ctypes.addressof(buf))),
                                                              ctypes.POINTER(ctypes.c_char_p)))
    buf.value = b"clobbered"
    assert o.get("String_in") == "original" and o.get("String_out") == "original"


FT3_EXTREMES = {
    "Float32": [float(np.float32(0.1)), float(np.finfo(np.float32).max), -float(np.finfo(np.float32).tiny)],
    "Float64": [0.1, 5e-324, -1.7976931348623157e308],
    "Int8": [-128, 127], "UInt8": [0, 255],
    "Int16": [-32768, 32767], "UInt16": [0, 65535],
    "Int32": [-2147483648, 2147483647], "UInt32": [0, 4294967295],
    "Int64": [-9223372036854775808, 9223372036854775807], "UInt64": [0, 18446744073709551615],
    "Boolean": [True, False],
    "String": ["", "Grüße ✓ \"quoted\"", "y" * 5000],
}


def test_feedthrough3_round_trips_extremes_of_every_type_exactly(open_fmu):
    o = open_fmu("Feedthrough3")
    for t, values in FT3_EXTREMES.items():
        o.set(f"{t}_param", values[-1])
    o.start()
    for t, values in FT3_EXTREMES.items():
        assert o.get(f"{t}_param_out") == values[-1], t
    time = 0.0
    for i in range(3):
        for t, values in FT3_EXTREMES.items():
            o.set(f"{t}_in", values[i % len(values)])
        for t, values in FT3_EXTREMES.items():
            got = o.get(f"{t}_out")
            assert got == values[i % len(values)] and type(got) is type(values[i % len(values)]), (t, got)
        o.step(time, 0.1)
        time += 0.1
        for t, values in FT3_EXTREMES.items():
            assert o.get(f"{t}_out") == values[i % len(values)], t
    # int64 / uint64 extremes through the raw calls, too
    vr = (ctypes.c_uint32 * 2)(o.vr["Int64_in"], o.vr["Int64_param"])
    vals = (ctypes.c_int64 * 2)(-9223372036854775808, 9223372036854775807)
    o.fmu.fmi3SetInt64(o.fmu.component, vr, 2, vals, 2)
    assert o.fmu.getInt64([o.vr["Int64_out"], o.vr["Int64_param_out"]]) == [-9223372036854775808,
                                                                          9223372036854775807]
    assert o.fmu.getUInt64([o.vr["UInt64_in"]]) == [0]
    o.fmu.setUInt64([o.vr["UInt64_in"]], [18446744073709551615])
    assert o.fmu.getUInt64([o.vr["UInt64_out"]]) == [18446744073709551615]
    nan = float("nan")
    o.set("Float64_in", nan)
    assert math.isnan(o.get("Float64_out"))


def test_feedthrough3_value_references_follow_the_documented_layout(unpacked):
    md, _ = unpacked["Feedthrough3"]
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for i, t in enumerate(FT3_EXTREMES):
        assert [vr[f"{t}_in"], vr[f"{t}_out"], vr[f"{t}_param"], vr[f"{t}_param_out"]] == \
               [1 + 4 * i, 2 + 4 * i, 3 + 4 * i, 4 + 4 * i]


def test_feedthrough3_copies_strings_and_keeps_them_in_fmu_state(open_fmu):
    o = open_fmu("Feedthrough3")
    o.start()
    buf = ctypes.create_string_buffer(b"original")
    vr = (ctypes.c_uint32 * 1)(o.vr["String_in"])
    o.fmu.fmi3SetString(o.fmu.component, vr, 1,
                        ctypes.cast(ctypes.pointer(ctypes.c_char_p(ctypes.addressof(buf))),
                                    ctypes.POINTER(ctypes.c_char_p)), 1)
    buf.value = b"clobbered"
    assert o.get("String_out") == "original"
    state = o.fmu.getFMUState()
    blob = o.fmu.serializeFMUState(state)
    o.set("String_in", "changed")
    o.fmu.setFMUState(state)
    assert o.get("String_out") == "original"
    o.set("String_in", "changed again")
    restored = o.fmu.deserializeFMUState(blob)
    o.fmu.setFMUState(restored)
    assert o.get("String_in") == "original"
    o.fmu.freeFMUState(restored)
    o.fmu.freeFMUState(state)
    with pytest.raises(FMICallException):
        o.fmu.fmi3SetString(o.fmu.component, vr, 1, (ctypes.c_char_p * 1)(None), 1)  # NULL string


# ---------------------------------------------------------------------------- TableParams3

def test_table_params3_array_parameter_round_trips_row_major(open_fmu, unpacked):
    md, _ = unpacked["TableParams3"]
    curve = next(v for v in md.modelVariables if v.name == "CURVE")
    assert curve.valueReference == 1 and [d.start for d in curve.dimensions] == [3, 2] and curve.unit == "N"
    assert [v.valueReference for v in md.modelVariables] == [0, 1, 7, 8]  # VRs 2..6: CURVE's further elements
    o = open_fmu("TableParams3")
    assert o.get("CURVE") == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
    assert (o.get("curve_sum"), o.get("curve_last")) == (210.0, 60.0)  # 10 + 20 + ... + 60; row 3, column 2
    o.set("CURVE", [1.0, 2.0, 3.0, 4.0, 5.0, 6.5])
    o.start()
    assert o.get("CURVE") == [1.0, 2.0, 3.0, 4.0, 5.0, 6.5]
    assert (o.get("curve_sum"), o.get("curve_last")) == (21.5, 6.5)
    # an array with another variable in one call: nValues counts the elements
    assert o.fmu.getFloat64([1, 8], nValues=7) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.5, 6.5]
    with pytest.raises(FMICallException):
        o.fmu.getFloat64([1])  # nValues=1 for 6 elements
    with pytest.raises(FMICallException):
        o.fmu.getFloat64([3])  # inside the array: no variable
    with pytest.raises(FMICallException):
        o.set("CURVE", [0.0] * 6)  # a fixed parameter, after initialization
    assert sum("nValues=1 but the 1 value reference(s) have 6 value(s)" in m for _, _, m in o.messages) == 1


def test_table_params3_keeps_the_array_in_fmu_state(open_fmu):
    o = open_fmu("TableParams3")
    o.set("CURVE", [1.0] * 6)
    state = o.fmu.getFMUState()
    blob = o.fmu.serializeFMUState(state)
    o.set("CURVE", [2.0] * 6)
    o.fmu.setFMUState(state)
    assert o.get("CURVE") == [1.0] * 6
    o.set("CURVE", [3.0] * 6)
    restored = o.fmu.deserializeFMUState(blob)
    o.fmu.setFMUState(restored)
    assert o.get("curve_sum") == 6.0
    o.fmu.freeFMUState(restored)
    o.fmu.freeFMUState(state)


# ---------------------------------------------------------------------------- Faulty

def test_faulty_mode_1_raises_at_fail_at_with_a_log_message(test_fmus):
    messages, times = [], []

    def logger(env, inst, status, category, message):
        messages.append((inst.decode(), status, category.decode(), message.decode()))

    with pytest.raises(FMICallException) as exc:
        simulate(test_fmus["Faulty"], start_values={"mode": 1, "fail_at": 0.5, "u": 2.0},
                     stop_time=1.0, output_interval=0.1, logger=logger,
                     step_finished=lambda t, rec: times.append(t) or True)
    assert exc.value.function == "fmi2DoStep" and exc.value.status == ERROR
    assert times[-1] == pytest.approx(0.5) and len(times) == 5  # the step starting at 0.5 failed
    assert messages == [("Faulty", ERROR, "logStatusError", "Faulty: failing on request at t=0.5")]


def test_faulty3_mode_1_raises_at_fail_at_with_a_log_message(open_fmu):
    o = open_fmu("Faulty3")
    o.set("mode", 1)
    o.set("fail_at", 0.5)
    o.start()
    for k in range(5):
        o.step(k * 0.1, 0.1)
    with pytest.raises(FMICallException) as exc:
        o.step(0.5, 0.1)
    assert exc.value.status == ERROR
    assert o.messages == [(ERROR, "logStatusError", "Faulty: failing on request at t=0.5")]
    with pytest.raises(FMICallException):
        o.step(0.5, 0.1)  # an instance in error state steps no more
    o.fmu.terminate()


def test_faulty_y_follows_u_and_mode_0_never_fails(test_fmus):
    r = simulate(test_fmus["Faulty"], start_values={"u": 7.0, "fail_at": 0.0}, stop_time=2.0,
                     output_interval=0.5)
    assert r["time"][-1] == 2.0 and np.all(r["y"] == 7.0)


def test_faulty_mode_3_is_fatal(open_fmu):
    o = open_fmu("Faulty")
    o.set("mode", 3)
    o.start()
    o.step(0.0, 1.0)
    with pytest.raises(FMICallException) as exc:
        o.step(1.0, 1.0)
    assert exc.value.status == FATAL
    assert o.messages[-1][:2] == (FATAL, "logStatusFatal")


@pytest.mark.parametrize("mode,terminated", [(2, False), (4, True)], ids=["2-plain-discard", "4-terminate"])
def test_faulty_discard_modes_keep_the_last_successful_time(open_fmu, mode, terminated):
    """Mode 2 discards the step (the master may go on), mode 4 discards it and asks to end the
    run: fmi2Terminated tells them apart; neither computed anything past fail_at."""
    o = open_fmu("Faulty")
    o.set("mode", mode)
    o.set("fail_at", 0.3)
    o.start()
    o.step(0.0, 0.3)
    with pytest.raises(FMICallException) as exc:
        o.step(0.3, 0.1)
    assert exc.value.status == DISCARD
    assert o.fmu.getBooleanStatus(fmi2Terminated) is terminated
    assert o.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.3
    assert o.get("time") == 0.3
    if terminated:
        with pytest.raises(FMICallException):
            o.step(0.3, 0.1)  # termination was asked for: no more steps
    o.fmu.terminate()


def test_faulty_mode_4_ends_fmpys_run_at_the_last_successful_time(test_fmus):
    # fmpy's master ends the run at fmi2LastSuccessfulTime when fmi2Terminated is true
    r = simulate(test_fmus["Faulty"], start_values={"mode": 4, "fail_at": 0.5, "u": 3.0},
                     stop_time=1.0, output_interval=0.1)
    assert r["time"][-1] == pytest.approx(0.5)


def raw_step3(o, t, h):
    """fmi3DoStep with its out-arguments, also when it returns a non-OK status."""
    ev, term, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
    status = OK
    try:
        o.fmu.fmi3DoStep(o.fmu.component, t, h, fmi3Boolean(True), ctypes.byref(ev), ctypes.byref(term),
                         ctypes.byref(early), ctypes.byref(last))
    except FMICallException as e:  # fmpy raises after the call returned: the out-arguments are set
        status = e.status
    return status, bool(term.value), last.value, bool(ev.value), bool(early.value)


def test_faulty3_modes_2_3_and_4(open_fmu, test_fmus):
    o = open_fmu("Faulty3", "discard")
    o.set("mode", 2), o.set("fail_at", 0.5)
    o.start()
    assert raw_step3(o, 0.0, 0.5) == (OK, False, 0.5, False, False)
    assert raw_step3(o, 0.5, 0.5) == (DISCARD, False, 0.5, False, False)
    o.fmu.terminate()

    o = open_fmu("Faulty3", "fatal")
    o.set("mode", 3)
    o.start()
    assert raw_step3(o, 0.0, 1.0)[0] == OK
    assert raw_step3(o, 1.0, 0.5)[0] == FATAL

    o = open_fmu("Faulty3", "terminate")
    o.set("mode", 4), o.set("fail_at", 0.5)
    o.start()
    assert raw_step3(o, 0.0, 0.5) == (OK, False, 0.5, False, False)
    assert raw_step3(o, 0.5, 0.25) == (OK, True, 0.75, False, False)  # the step completed
    assert o.get("time") == 0.75
    assert raw_step3(o, 0.75, 0.25)[0] == ERROR  # termination was asked for: no more steps
    o.fmu.terminate()
    # fmpy's master stops after the step that asked for termination
    r = simulate(test_fmus["Faulty3"], start_values={"mode": 4, "fail_at": 0.5, "u": 3.0},
                     stop_time=1.0, output_interval=0.1)
    assert r["time"][-1] == pytest.approx(0.6) and np.all(r["y"] == 3.0)


@pytest.mark.parametrize("name", ["Faulty", "Faulty3"])
@pytest.mark.parametrize("when", ["before", "during"])
def test_faulty_mode_8_fails_initialization(open_fmu, name, when):
    o = open_fmu(name)
    with pytest.raises(FMICallException) as exc:
        if when == "before":
            o.start(before_init=lambda: o.set("mode", 8))
        else:  # set in Initialization Mode: exitInitializationMode fails
            if name == "Faulty":
                o.fmu.setupExperiment(startTime=0.0)
                o.fmu.enterInitializationMode()
            else:
                o.fmu.enterInitializationMode(startTime=0.0)
            o.set("mode", 8)
            o.fmu.exitInitializationMode()
    assert exc.value.status == ERROR
    assert exc.value.function.endswith("ExitInitializationMode" if when == "during" else "EnterInitializationMode")
    assert o.messages[-1][0] == ERROR and "failing initialization on request" in o.messages[-1][2]


CRASH_SCRIPT = r"""
import ctypes, sys
so, version, token, mode = sys.argv[1], sys.argv[2], sys.argv[3].encode(), int(sys.argv[4])
lib = ctypes.CDLL(so)
P, D = ctypes.c_void_p, ctypes.c_double
vr = (ctypes.c_uint32 * 1)(1)  # mode
if version == "2":
    class Callbacks(ctypes.Structure):  # no logger: the FMU must cope
        _fields_ = [(n, P) for n in ("logger", "allocateMemory", "freeMemory", "stepFinished", "env")]
    cb = Callbacks()
    lib.fmi2Instantiate.restype = P
    c = P(lib.fmi2Instantiate(b"crash", 1, token, b"", ctypes.byref(cb), 0, 0))
    lib.fmi2DoStep.argtypes = [P, D, D, ctypes.c_int]
    lib.fmi2SetupExperiment.argtypes = [P, ctypes.c_int, D, D, ctypes.c_int, D]
    assert lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0
    assert lib.fmi2SetInteger(c, vr, ctypes.c_size_t(1), (ctypes.c_int32 * 1)(mode)) == 0
    assert lib.fmi2EnterInitializationMode(c) == 0 and lib.fmi2ExitInitializationMode(c) == 0
    assert lib.fmi2DoStep(c, 0.0, 1.0, 1) == 0  # fail_at = 1
    print("stepping", flush=True)
    print("returned", lib.fmi2DoStep(c, 1.0, 1.0, 1), flush=True)
else:
    lib.fmi3InstantiateCoSimulation.restype = P
    lib.fmi3InstantiateCoSimulation.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool,
                                                ctypes.c_bool, ctypes.c_bool, ctypes.c_bool, P, ctypes.c_size_t,
                                                P, P, P]
    c = P(lib.fmi3InstantiateCoSimulation(b"crash", token, b"", False, False, False, False, None, 0, None, None, None))
    lib.fmi3EnterInitializationMode.argtypes = [P, ctypes.c_bool, D, D, ctypes.c_bool, D]
    lib.fmi3DoStep.argtypes = [P, D, D, ctypes.c_bool, P, P, P, P]
    assert lib.fmi3SetInt32(c, vr, ctypes.c_size_t(1), (ctypes.c_int32 * 1)(mode), ctypes.c_size_t(1)) == 0
    assert lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == 0
    assert lib.fmi3ExitInitializationMode(c) == 0
    b = [ctypes.c_bool() for _ in range(3)]
    t = ctypes.c_double()
    args = [ctypes.cast(ctypes.byref(x), P) for x in b + [t]]
    assert lib.fmi3DoStep(c, 0.0, 1.0, True, *args) == 0
    print("stepping", flush=True)
    print("returned", lib.fmi3DoStep(c, 1.0, 1.0, True, *args), flush=True)
"""


def run_crash(unpacked, name, mode, timeout):
    md, unzipdir = unpacked[name]
    folder = "linux64" if md.fmiVersion == "2.0" else "x86_64-linux"
    so = Path(unzipdir) / "binaries" / folder / f"{name}.so"
    if not so.exists():
        so = next((Path(unzipdir) / "binaries").glob(f"*/{name}.so"))
    return subprocess.run([sys.executable, "-c", CRASH_SCRIPT, str(so), md.fmiVersion[0], md.guid, str(mode)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("name", ["Faulty", "Faulty3"])
@pytest.mark.parametrize("mode, sig", [(5, signal.SIGSEGV), (6, signal.SIGABRT)], ids=["segfault", "abort"])
def test_faulty_crashes_the_process_on_request(unpacked, name, mode, sig):
    proc = run_crash(unpacked, name, mode, timeout=30)
    assert proc.returncode == -sig, (proc.returncode, proc.stdout, proc.stderr)
    assert proc.stdout == "stepping\n"


@pytest.mark.parametrize("name", ["Faulty", "Faulty3"])
def test_faulty_mode_7_hangs(unpacked, name):
    with pytest.raises(subprocess.TimeoutExpired) as exc:  # subprocess.run kills the child
        run_crash(unpacked, name, 7, timeout=1.0)
    out = exc.value.stdout
    assert (out.decode() if isinstance(out, bytes) else out) == "stepping\n"


# ---------------------------------------------------------------------------- FixedStep

def test_fixedstep_takes_its_own_step_size(test_fmus):
    r = simulate(test_fmus["FixedStep"])  # DefaultExperiment: stop 1, step 0.002
    assert r["time"][-1] == pytest.approx(1.0) and r["steps_taken"][-1] == 500


def test_fixedstep_refuses_another_step_size(test_fmus):
    messages = []
    with pytest.raises(FMICallException) as exc:
        simulate(test_fmus["FixedStep"], output_interval=0.001,
                     logger=lambda env, inst, status, cat, msg: messages.append(msg.decode()))
    assert exc.value.function == "fmi2DoStep" and exc.value.status == ERROR
    assert len(messages) == 1 and "0.001" in messages[0] and "rejected" in messages[0]


def test_fixedstep3_accepts_whole_multiples_of_its_internal_step(test_fmus, open_fmu):
    md = read_model_description(str(test_fmus["FixedStep3"]))
    assert float(md.coSimulation.fixedInternalStepSize) == 0.002
    r = simulate(test_fmus["FixedStep3"], output_interval=0.01)
    assert r["time"][-1] == pytest.approx(1.0) and r["steps_taken"][-1] == 500
    o = open_fmu("FixedStep3")
    o.start()
    o.step(0.0, 0.002)
    o.step(0.002, 0.02)
    assert o.get("steps_taken") == 11
    for bad in (0.003, 0.001, 0.0):
        with pytest.raises(FMICallException) as exc:
            o.step(0.022, bad)
        assert exc.value.status == ERROR
        o.fmu.reset()
        o.start(start_time=0.022)
    assert sum("whole multiple of 0.002" in m for _, _, m in o.messages) == 3


# ---------------------------------------------------------------------------- logging

@pytest.mark.parametrize("name", ["Gain", "Gain3"])
def test_debug_logging_is_off_unless_asked_for(open_fmu, name):
    quiet = open_fmu(name, "quiet")
    quiet.start()
    quiet.step(0.0, 0.1)
    quiet.fmu.terminate()
    assert quiet.messages == []
    chatty = open_fmu(name, "chatty", logging_on=True)
    chatty.start()
    chatty.fmu.terminate()
    assert chatty.messages and all(s == OK and c == "logEvents" for s, c, _ in chatty.messages)
