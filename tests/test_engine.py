"""The stepping contract, checked tick by tick against hand-calculated values.

Systems are built directly as SystemStructure records here (the SSP reader has its own
tests); the FMUs are the project's test FMUs, compiled from tests/fmus by the fixture.
"""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator.engine.simulation import Engine
from orchestrator.errors import FmuCallError, SimulationError, ValidationError
from orchestrator.plan import build_plan
from orchestrator.results import TickRecorder
from orchestrator.ssp.model import Component, Connection, Connector, ParameterValue, SystemStructure, Transformation


def system(components, connections=(), *, h=0.1, stop=1.0, connectors=()):
    return SystemStructure(name="t", file="test.ssd", ssp_version="1.0", components=tuple(components),
                           connections=tuple(connections), connectors=tuple(connectors), base_step=h,
                           start_time=0.0, stop_time=stop)


def comp(name, fmu, rate=None, **params):
    pv = tuple(ParameterValue(k, "Real" if isinstance(v, float) else "Integer", v) for k, v in params.items())
    return Component(name, str(fmu), parameters=pv, rate=rate)


def run_ticks(plan):
    """Run the plan to its end; return {signal: array over ticks 0..N}."""
    engine = Engine(plan)
    engine.initialize()
    rec = TickRecorder(engine, capacity=plan.n_end + 2)
    try:
        engine.advance(plan.n_end)
        engine.loop.snapshot(engine.tick)
        ticks, f64, i64 = rec.drain()
    finally:
        engine.close()
    assert list(ticks) == list(range(plan.n_end + 1))
    out = {}
    for s in plan.signals:
        out[s.name] = (f64 if s.store == 0 else i64)[:, s.slot].copy()
    return out


def test_integrator_at_rate_3_fed_by_ramp_at_rate_1(test_fmus):
    # Counter (k=1) outputs ramp = slope * t_end, committed at the end of each step, so
    # ramp committed at tick m is m*h. Integrator (k=3) steps at ticks 0, 3, 6, ...:
    # reads u = ramp(n) = n*h, adds u*3h, commits at n+3 and holds in between.
    h, slope = 0.1, 1.0
    plan = build_plan(system([comp("ramp", test_fmus["Counter"], slope=slope),
                              comp("int", test_fmus["Integrator"], rate=3)],
                             [Connection("ramp", "ramp", "int", "u")], h=h, stop=1.2))
    r = run_ticks(plan)
    expected_x, x = [], 0.0
    for m in range(plan.n_end + 1):
        if m >= 3 and m % 3 == 0:
            n = m - 3
            x += (slope * n * h) * (3 * h)
        expected_x.append(x)
    assert r["ramp.ramp"] == pytest.approx([slope * m * h for m in range(plan.n_end + 1)], rel=1e-12, abs=1e-15)
    assert r["int.x"] == pytest.approx(expected_x, rel=1e-12, abs=1e-15)
    # the integrator's input is fed at its own ticks only, and holds between them
    assert r["int.u"][6] == pytest.approx(0.6) and r["int.u"][7] == pytest.approx(0.6)
    # hand values: x(6) = 0.3 * 0.3 = 0.09, x(9) = 0.09 + 0.6 * 0.3 = 0.27
    assert r["int.x"][6] == pytest.approx(0.09) and r["int.x"][8] == pytest.approx(0.09)
    assert r["int.x"][9] == pytest.approx(0.27)


def test_gain_at_rate_2_commits_two_ticks_later(test_fmus):
    # count committed at tick m is m (one increment per step); the gain (k=2, factor 3)
    # stepping at n reads count(n)=n and commits 3n at n+2.
    plan = build_plan(system([comp("cnt", test_fmus["Counter"]), comp("g", test_fmus["Gain"], rate=2, k=3.0)],
                             [Connection("cnt", "count", "g", "u")], h=0.01, stop=0.1))
    r = run_ticks(plan)
    assert list(r["cnt.count"]) == list(range(11))
    expected = [0.0, 0.0] + [3.0 * (2 * ((m - 2) // 2)) for m in range(2, 11)]
    assert list(r["g.y"]) == expected


def test_order_of_components_never_changes_results(test_fmus):
    def build(order):
        comps = {"ramp": comp("ramp", test_fmus["Counter"], slope=2.0),
                 "g": comp("g", test_fmus["Gain"], rate=2, k=-0.5),
                 "i1": comp("i1", test_fmus["Integrator"], rate=3),
                 "i2": comp("i2", test_fmus["Integrator"])}
        cons = [Connection("ramp", "ramp", "i1", "u"), Connection("i1", "x", "g", "u"),
                Connection("g", "y", "i2", "u")]
        return build_plan(system([comps[n] for n in order], cons, h=0.01, stop=0.6))

    a = run_ticks(build(["ramp", "g", "i1", "i2"]))
    b = run_ticks(build(["i2", "i1", "g", "ramp"]))
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_initialization_settles_a_loop(test_fmus):
    # two Loop FMUs in a ring, y = 0.5 u + 1: the fixed point is y = 2 for both
    plan = build_plan(system([comp("a", test_fmus["Loop"]), comp("b", test_fmus["Loop"])],
                             [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")], stop=0.2))
    engine = Engine(plan)
    try:
        engine.initialize()
        assert engine.read("a.y") == pytest.approx(2.0, rel=1e-11)
        assert engine.read("b.y") == pytest.approx(2.0, rel=1e-11)
    finally:
        engine.close()


def test_initialization_loop_that_does_not_settle_is_named(test_fmus):
    plan = build_plan(system([comp("a", test_fmus["Loop"], a=1.0), comp("b", test_fmus["Loop"], a=1.0)],
                             [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")], stop=0.2))
    engine = Engine(plan)
    with pytest.raises(SimulationError) as info:
        engine.initialize()
    msg = str(info.value)
    assert "did not settle" in msg and "a.y -> b.u" in msg and "b.y -> a.u" in msg
    engine.close()


def test_writes_take_effect_at_the_next_tick_boundary_and_are_logged(test_fmus):
    plan = build_plan(system([comp("i", test_fmus["Integrator"])], h=0.1, stop=1.0))
    engine = Engine(plan)
    engine.initialize()
    try:
        engine.advance(3)
        engine.write("i.u", 2.0)
        assert engine.read("i.u") == 0.0  # not yet: queued for the boundary
        engine.advance(5)
        # steps at ticks 3 and 4 integrate u=2 over 0.1 s each
        assert engine.read("i.x") == pytest.approx(0.4)
        assert [(e.tick, e.name, e.value, e.kind) for e in engine.events] == [(3, "i.u", 2.0, "write")]
    finally:
        engine.close()


def test_override_forces_a_signal_until_released(test_fmus):
    plan = build_plan(system([comp("src", test_fmus["Counter"]), comp("g", test_fmus["Gain"], k=1.0)],
                             [Connection("src", "ramp", "g", "u")], h=0.1, stop=1.0))
    engine = Engine(plan)
    engine.initialize()
    try:
        engine.override("src.ramp", 5.0)  # a stuck sensor
        engine.advance(4)
        assert engine.read("src.ramp") == 5.0
        assert engine.read("g.y") == 5.0
        assert engine.overrides == {"src.ramp": 5.0}
        engine.release("src.ramp")
        engine.advance(6)
        assert engine.read("src.ramp") == pytest.approx(0.6)
        assert engine.overrides == {}
    finally:
        engine.close()


def test_fmu_asking_to_terminate_ends_the_run_cleanly(test_fmus):
    # Faulty (FMI 2) discards the step from 0.5 (last successful time 0.5): the run ends at
    # tick 5; Faulty3 completes it (lastSuccessfulTime 0.6): the step is kept, tick 6
    for name, tick in (("Faulty", 5), ("Faulty3", 6)):
        plan = build_plan(system([comp("f", test_fmus[name], mode=4, fail_at=0.5)], h=0.1, stop=1.0))
        engine = Engine(plan)
        engine.initialize()
        try:
            engine.advance(plan.n_end)
            assert engine.ended is not None and engine.ended.reason == "terminated"
            assert engine.ended.component == "f"
            assert engine.tick == tick
        finally:
            engine.close()


@pytest.mark.parametrize("name,status", [("Faulty", "fmi2Error"), ("Faulty3", "fmi3Error")])
def test_failing_fmu_names_itself_time_status_and_log(test_fmus, name, status):
    plan = build_plan(system([comp("f", test_fmus[name], mode=1, fail_at=0.3)], h=0.1, stop=1.0))
    engine = Engine(plan)
    engine.initialize()
    try:
        with pytest.raises(FmuCallError) as info:
            engine.advance(plan.n_end)
        err = info.value
        assert err.instance == "f" and err.status == status
        assert err.time == pytest.approx(0.3)
        assert any("fail" in line.lower() for line in err.log)
        assert "'f'" in str(err) and "t=0.3" in str(err)
    finally:
        engine.close()


def test_fmu_failing_in_initialization(test_fmus):
    plan = build_plan(system([comp("f", test_fmus["Faulty"], mode=8)], stop=0.5))
    engine = Engine(plan)
    with pytest.raises(FmuCallError) as info:
        engine.initialize()
    assert "InitializationMode" in info.value.function
    engine.close()


def test_fixed_step_fmus_are_rejected_with_the_step_they_take(test_fmus):
    with pytest.raises(ValidationError) as info:
        build_plan(system([comp("f", test_fmus["FixedStep"])], h=0.001, stop=0.1))
    assert "0.002" in str(info.value)
    build_plan(system([comp("f", test_fmus["FixedStep"], rate=2)], h=0.001, stop=0.1))  # 2 * 1 ms fits
    # FMI 3 fixedInternalStepSize is advisory: a step that is not a multiple is a note
    plan = build_plan(system([comp("f", test_fmus["FixedStep3"])], h=0.003, stop=0.3))
    assert any("fixedInternalStepSize" in n and "0.002" in n and "advisory" in n for n in plan.notes)
    plan = build_plan(system([comp("f", test_fmus["FixedStep3"], rate=2)], h=0.002, stop=0.2))  # 4 ms = 2 * 2 ms
    assert not any("fixedInternalStepSize" in n for n in plan.notes)


def test_int64_and_uint64_extremes_cross_a_connection_exactly(test_fmus):
    lo, hi = -9223372036854775808, 18446744073709551615
    a = Component("a", str(test_fmus["Feedthrough3"]),
                  parameters=(ParameterValue("Int64_in", "Integer", lo), ParameterValue("UInt64_in", "Integer", hi)))
    b = Component("b", str(test_fmus["Feedthrough3"]))
    plan = build_plan(system([a, b], [Connection("a", "Int64_out", "b", "Int64_in"),
                                      Connection("a", "UInt64_out", "b", "UInt64_in")], stop=0.3))
    engine = Engine(plan)
    engine.initialize()
    try:
        engine.advance(plan.n_end)
        assert engine.read("b.Int64_out") == lo
        assert engine.read("b.UInt64_out") == hi
    finally:
        engine.close()


def test_plan_reports_every_problem_at_once(test_fmus):
    bad = system([comp("g", test_fmus["Gain"]), comp("i", test_fmus["Integrator"]),
                  comp("c", test_fmus["Counter"])],
                 [Connection("g", "nope", "i", "u"),  # unknown connector
                  Connection("ghost", "y", "i", "u"),  # unknown component
                  Connection("g", "y", "i", "u"), Connection("c", "ramp", "i", "u")])  # two sources
    with pytest.raises(ValidationError) as info:
        build_plan(bad)
    text = "\n".join(info.value.problems)
    assert "has no variable 'nope'" in text
    assert "component 'ghost'" in text
    assert "driven by two sources" in text
    assert len(info.value.problems) >= 3


def test_incompatible_units_and_type_mismatch(test_fmus):
    g = Component("g", str(test_fmus["Gain"]), connectors=(Connector("y", "output", "Real", "m"),))
    i = Component("i", str(test_fmus["Integrator"]), connectors=(Connector("u", "input", "Real", "s"),))
    with pytest.raises(ValidationError) as info:
        build_plan(system([g, i], [Connection("g", "y", "i", "u")]))
    assert "incompatible units" in str(info.value)
    f = comp("f", test_fmus["Feedthrough"])
    with pytest.raises(ValidationError) as info:
        build_plan(system([f, comp("i", test_fmus["Integrator"])], [Connection("f", "Boolean_out", "i", "u")]))
    assert "type mismatch" in str(info.value)


def _kmh_into_ms(test_fmus, factor, offset, **connection_options):
    """The plan of a Gain putting out 36 km/h into an Integrator taking m/s, through the SSP
    linear transformation ``factor * x + offset`` (h = stop = 0.1 s)."""
    g = Component("g", str(test_fmus["Gain"]), connectors=(Connector("y", "output", "Real", "km/h"),),
                  parameters=(ParameterValue("k", "Real", 1.0), ParameterValue("u", "Real", 36.0)))
    i = Component("i", str(test_fmus["Integrator"]), connectors=(Connector("u", "input", "Real", "m/s"),))
    connection = Connection("g", "y", "i", "u", Transformation("linear", factor, offset), **connection_options)
    return build_plan(system([g, i], [connection], h=0.1, stop=0.1))


def test_unit_conversion_and_linear_transformation(test_fmus):
    # km/h -> m/s is x/3.6 first, then the SSP transformation doubles (2 * 36/3.6 = 20 m/s)
    r = run_ticks(_kmh_into_ms(test_fmus, 2.0, 0.0))
    assert r["i.u"][0] == pytest.approx(36.0 * 2 / 3.6)  # 20 m/s
    assert r["i.x"][1] == pytest.approx(2.0)  # 20 m/s over 0.1 s


def test_system_inputs_and_outputs(test_fmus):
    conns = (Connector("speed", "input", "Real", None), Connector("dist", "output", "Real", None))
    plan = build_plan(system([comp("i", test_fmus["Integrator"])],
                             [Connection("", "speed", "i", "u"), Connection("i", "x", "", "dist")],
                             connectors=conns, h=0.1, stop=1.0), params={"speed": "3"})
    r = run_ticks(plan)
    assert r["speed"][0] == 3.0
    assert r["dist"] == pytest.approx([0.3 * m for m in range(11)])


def test_unit_conversion_comes_before_the_transformation(test_fmus):
    # SSP order: 36 km/h -> 10 m/s, then +1 -> 11 m/s (the other order would give 10.28)
    assert run_ticks(_kmh_into_ms(test_fmus, 1.0, 1.0))["i.u"][0] == pytest.approx(11.0)
    suppressed = _kmh_into_ms(test_fmus, 1.0, 1.0, suppress_unit_conversion=True)
    assert run_ticks(suppressed)["i.u"][0] == pytest.approx(37.0)


def test_boolean_and_integer_mapping_transformations(test_fmus):
    # SSP mapping: Integer 1 -> 10, 2 -> 20 (unmapped values pass through); Boolean true -> false
    a = Component("a", str(test_fmus["Feedthrough"]),
                  parameters=(ParameterValue("Integer_in", "Integer", 2), ParameterValue("Boolean_in", "Boolean", True)))
    b = Component("b", str(test_fmus["Feedthrough"]))
    plan = build_plan(system([a, b], [
        Connection("a", "Integer_out", "b", "Integer_in", Transformation("integer_map", mapping=((1, 10), (2, 20)))),
        Connection("a", "Boolean_out", "b", "Boolean_in",
                   Transformation("boolean_map", mapping=((True, False), (False, True))))], stop=0.2))
    r = run_ticks(plan)
    assert list(r["b.Integer_in"]) == [20, 20, 20]
    assert list(r["b.Integer_out"][1:]) == [20, 20]  # the output follows one step later
    assert list(r["b.Boolean_in"]) == [0, 0, 0]


def test_every_fmi3_type_crosses_a_connection_without_loss(test_fmus):
    extremes = {"Float32": 1.5, "Float64": -2.2250738585072014e-308, "Int8": -128, "UInt8": 255,
                "Int16": -32768, "UInt16": 65535, "Int32": -2147483648, "UInt32": 4294967295,
                "Int64": -9223372036854775808, "UInt64": 18446744073709551615, "Boolean": True}
    kind = lambda t: "Real" if t.startswith("Float") else "Boolean" if t == "Boolean" else "Integer"  # noqa: E731
    a = Component("a", str(test_fmus["Feedthrough3"]),
                  parameters=tuple(ParameterValue(f"{t}_in", kind(t), v) for t, v in extremes.items()))
    b = Component("b", str(test_fmus["Feedthrough3"]))
    plan = build_plan(system([a, b], [Connection("a", f"{t}_out", "b", f"{t}_in") for t in extremes], stop=0.2))
    engine = Engine(plan)
    engine.initialize()
    try:
        engine.advance(plan.n_end)
        for t, v in extremes.items():
            got = engine.read(f"b.{t}_out")
            assert got == v and type(got) is type(v), t
    finally:
        engine.close()


@pytest.mark.parametrize("mode,status", [(2, "fmi2Discard"), (3, "fmi2Fatal")])
def test_discard_and_fatal_are_errors_naming_the_status(test_fmus, mode, status):
    plan = build_plan(system([comp("f", test_fmus["Faulty"], mode=mode, fail_at=0.2)], h=0.1, stop=1.0))
    engine = Engine(plan)
    engine.initialize()
    try:
        with pytest.raises(FmuCallError) as info:
            engine.advance(plan.n_end)
        assert info.value.status == status and info.value.time == pytest.approx(0.2)
    finally:
        engine.close()


def test_missed_deadlines_are_counted_or_stop_the_run(test_fmus):
    import time as _time

    # a 2 us period cannot be kept on a general-purpose OS: every tick misses
    plan = build_plan(system([comp("c", test_fmus["Counter"])], h=2e-6, stop=0.002))
    engine = Engine(plan)
    engine.initialize()
    try:
        pacing = (_time.monotonic_ns() + 1_000_000, 0, 2000, False, 0)
        engine.advance(plan.n_end, pacing=pacing)
        assert engine.tick == plan.n_end and engine.stats[0]["misses"] > 0
    finally:
        engine.close()
    engine = Engine(plan)
    engine.initialize()
    try:
        with pytest.raises(SimulationError, match="deadline missed at tick"):
            engine.advance(plan.n_end, pacing=(_time.monotonic_ns() + 1_000_000, 0, 2000, True, 0))
        assert engine.tick < plan.n_end
    finally:
        engine.close()


@pytest.mark.parametrize("fmu", ["Feedthrough", "Feedthrough3"])
def test_string_signals_cross_connections_with_the_stepping_contract(test_fmus, fmu):
    # a.String_out follows a.String_in; b (rate 2) reads it at its own ticks and commits
    # its copy two ticks later, like any other value
    a = Component("a", str(test_fmus[fmu]), parameters=(ParameterValue("String_in", "String", "hello"),))
    b = Component("b", str(test_fmus[fmu]), rate=2)
    plan = build_plan(system([a, b], [Connection("a", "String_out", "b", "String_in")], h=0.1, stop=0.6))
    engine = Engine(plan)
    engine.initialize()
    try:
        assert engine.read("b.String_in") == "hello"  # settled in initialization
        engine.write("a.String_in", "wörld")
        engine.advance(1)  # a steps 0 -> 1 with the new input, commits at 1
        assert engine.read("a.String_out") == "wörld"
        assert engine.read("b.String_in") == "hello"  # b was fed at tick 0
        engine.advance(3)  # b's step at tick 2 was fed the value committed at tick 1...
        assert engine.read("b.String_in") == "wörld" and engine.read("b.String_out") == "hello"
        engine.advance(4)  # ... and its output commits at tick 4
        assert engine.read("b.String_out") == "wörld"
    finally:
        engine.close()
    assert engine.read("b.String_out") == "wörld"  # still readable after close


def test_string_to_number_connection_is_a_type_mismatch(test_fmus):
    f = comp("f", test_fmus["Feedthrough"])
    with pytest.raises(ValidationError, match="type mismatch"):
        build_plan(system([f, comp("i", test_fmus["Integrator"])], [Connection("f", "String_out", "i", "u")]))
