"""``rtcosim info``: parameter values (the FMU's start and what a binding sets, with where it
comes from), the units of SSD connectors, and what every connection does to its value (unit
conversion, linear and mapping transformations), system outputs included. The expected
numbers are hand calculations: km/h -> m/s is x 1/3.6."""
from __future__ import annotations

import re
import shutil

import pytest

from tests.test_cli import rtcosim
from tests.test_ssp_new import KMH, MS, variant

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="infosys">
  <ssd:System name="infosys">
    <ssd:Connectors>
      <ssd:Connector name="v_out" kind="output"><ssc:Real unit="m/s"/></ssd:Connector>
      <ssd:Connector name="v_scaled" kind="output"><ssc:Real unit="m/s"/></ssd:Connector>
    </ssd:Connectors>
    <ssd:Elements>
      <ssd:Component name="sensor" source="sensor.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="speed" kind="output"><ssc:Real unit="km/h"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding source="gains.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="integ" source="integ.fmu">
        <ssd:Connectors>
          <ssd:Connector name="speed" kind="input"><ssc:Real unit="m/s"/></ssd:Connector>
          <ssd:Connector name="x" kind="output"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
            <ssv:Parameter name="x0"><ssv:Real value="1.5"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="cnt" source="Counter.fmu">
        <ssd:Connectors><ssd:Connector name="count" kind="output"><ssc:Integer/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="ft" source="Feedthrough.fmu">
        <ssd:Connectors><ssd:Connector name="Integer_in" kind="input"><ssc:Integer/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="sensor" startConnector="speed" endElement="integ" endConnector="speed"/>
      <ssd:Connection startElement="sensor" startConnector="speed" endConnector="v_out"/>
      <ssd:Connection startElement="sensor" startConnector="speed" endConnector="v_scaled" suppressUnitConversion="true">
        <ssc:LinearTransformation factor="2" offset="1"/>
      </ssd:Connection>
      <ssd:Connection startElement="cnt" startConnector="count" endElement="ft" endConnector="Integer_in">
        <ssc:IntegerMappingTransformation>
          <ssc:MapEntry source="1" target="10"/><ssc:MapEntry source="2" target="20"/>
        </ssc:IntegerMappingTransformation>
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="km/h"><ssc:BaseUnit m="1" s="-1" factor="0.2777777777777778"/></ssc:Unit>
    <ssc:Unit name="m/s"><ssc:BaseUnit m="1" s="-1"/></ssc:Unit>
    <ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""
SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="gains">
  <ssv:Parameters>
    <ssv:Parameter name="k"><ssv:Real value="3"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


@pytest.fixture
def infosys(tmp_path, test_fmus):
    # sensor: Gain with y renamed speed [km/h] (k starts at 2); integ: Integrator with u renamed speed [m/s]
    variant(test_fmus["Gain"], tmp_path / "sensor.fmu", {"y": "speed"}, {"speed": "km/h"}, [KMH])
    variant(test_fmus["Integrator"], tmp_path / "integ.fmu", {"u": "speed"}, {"speed": "m/s"}, [MS])
    for name in ("Counter", "Feedthrough"):
        shutil.copy(test_fmus[name], tmp_path / f"{name}.fmu")
    (tmp_path / "gains.ssv").write_text(SSV)
    path = tmp_path / "infosys.ssd"
    path.write_text(SSD)
    return path


def info(*args):
    proc = rtcosim("info", *args)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def section(text, name):
    """The lines of one section of the output (after 'name:' up to the next blank line)."""
    lines = text.split(f"\n{name}:")[1].split("\n\n")[0].splitlines()
    return [re.sub(r"\s+", " ", line).strip() for line in lines[1:] if line.strip()]


def test_parameter_values_start_and_binding_with_origin(infosys):
    out = info(infosys)
    params = section(out, "parameters")
    k = next(line for line in params if line.startswith("sensor.k "))
    assert k.startswith("sensor.k start 2 value 3") and "gains.ssv:4" in k
    x0 = next(line for line in params if line.startswith("integ.x0 "))
    assert x0.startswith("integ.x0 start 0 value 1.5") and "infosys.ssd:" in x0
    assert not any(line.startswith("cnt.slope ") for line in params)  # not bound: only with --all
    # --param wins and says so
    x0 = next(line for line in section(info(infosys, "--param", "integ.x0=2.25"), "parameters")
              if line.startswith("integ.x0 "))
    assert x0.startswith("integ.x0 start 0 value 2.25") and "--param integ.x0" in x0
    every = section(info(infosys, "--all"), "parameters")
    assert "cnt.slope start 1" in every  # the Counter's own start value


def test_ssd_connector_units_are_shown(infosys):
    signals = section(info(infosys), "signals")
    # the FMU declares no unit for integ.x; the SSD connector says m
    assert any(line.startswith("integ.x Float64 output") and line.endswith("SSD connector [m]") for line in signals)
    assert any(line.startswith("sensor.speed Float64 output [km/h]") and "SSD" not in line for line in signals)
    assert "v_out Float64 system_output [m/s]" in signals


def test_every_connection_shows_what_it_does(infosys):
    conns = section(info(infosys), "connections")
    assert "sensor.speed [km/h] -> integ.speed [m/s] (unit km/h -> m/s: x0.2777777778)" in conns
    assert "sensor.speed [km/h] -> v_out [m/s] (unit km/h -> m/s: x0.2777777778)" in conns  # a system output
    assert ("sensor.speed [km/h] -> v_scaled [m/s] (unit conversion km/h -> m/s suppressed; linear: x2 +1)"
            in conns)
    assert "cnt.count -> ft.Integer_in (integer map: 1->10, 2->20)" in conns
    assert len(conns) == 4
