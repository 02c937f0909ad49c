"""Regenerate the files that follow from the FMU specs (fmus/<name>/spec.py):

* each FMU's modelDescription.xml and the variable tables of its README.md (FMI 2.0,
  fmus/common/fmigen.py; its sources' model_vars.h is made at build time, see build.json);
* its FMI 3.0 build fmus/<name>_fmi3/: modelDescription.xml (FMI 3.0 co-simulation, the
  same variables), build.json (the same model sources with fmus/common/fmi3_cs.c) and a
  README.md;
* the SSP parameter sets ssp_configs/vehicle/*.ssv from the same defaults, and the vehicle
  system ssp_configs/vehicle/SystemStructure.ssd from the connection table below;
* the same system on the FMI 3.0 builds, ssp_configs/vehicle_fmi3/ (SystemStructure.ssd
  and copies of the vehicle's parameter sets and tyre file).

    python fmus/generate.py          # write the files
    python fmus/generate.py --check  # exit 1 if a committed file differs
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "common"))
import fmigen  # noqa: E402

# components whose parameter defaults are written into the SSP as <name>.ssv (the chassis
# without its tyre coefficients: those come from the .tir file)
SSV = {"chassis", "powertrain", "brake", "steering", "driver", "track", "esc"}


def load_spec(name: str):
    return fmigen.load_spec(HERE / name / "spec.py")


# ---------------------------------------------------------------- the vehicle system (SSP 1.0)

RATES = {"driver": 1, "chassis": 1, "steering": 1, "brake": 2, "powertrain": 2, "track": 1, "esc": 10}
WHEELS = ("fl", "fr", "rl", "rr")
# (root connector, kind, type, unit, description)
ROOT_INPUTS = [
    ("throttle", "Real", None, "accelerator pedal 0..1", "driver.throttle_in"),
    ("brake_pedal_force", "Real", "N", "brake pedal force", "driver.brake_in"),
    ("steering_wheel_angle", "Real", "rad", "steering-wheel angle", "driver.steering_in"),
    ("gear_selector", "Integer", None, "0 P, 1 R, 2 N, 3 D", "powertrain.gear_selector"),
    ("abs_enabled", "Boolean", None, "ABS on", "brake.abs_enabled"),
    ("road_friction", "Real", None, "road friction scale (1 = dry asphalt)", "chassis.mu"),
    ("esc_enabled", "Boolean", None, "ESC (stability and traction control) on", "esc.esc_enabled"),
] + [(f"road_friction_{w}", "Real", None, f"road friction under wheel {w}, times road_friction (mu-split)",
      f"chassis.mu_{w}") for w in ("fl", "fr", "rl", "rr")]
ROOT_OUTPUTS = [
    ("x", "chassis.x"), ("y", "chassis.y"), ("psi", "chassis.psi"), ("vx", "chassis.vx"), ("vy", "chassis.vy"),
    ("ax", "chassis.ax"), ("ay", "chassis.ay"), ("yaw_rate", "chassis.yaw_rate"), ("roll", "chassis.roll"),
    ("pitch", "chassis.pitch"), ("speed", "chassis.speed"), ("distance", "chassis.distance"),
    ("beta", "chassis.beta"), ("engine_speed", "powertrain.engine_speed"),
    ("engine_torque", "powertrain.engine_torque"), ("gear", "powertrain.gear"),
    ("fuel_flow", "powertrain.fuel_flow"), ("brake_pressure", "brake.p_master"),
    ("abs_active", "brake.abs_active"), ("steering_torque", "steering.steering_torque"),
    ("rack_position", "steering.rack_position"), ("delta_fl", "steering.delta_fl"),
    ("delta_fr", "steering.delta_fr"), ("path_error", "driver.path_error"),
    ("throttle_applied", "driver.throttle"), ("brake_force_applied", "driver.brake_pedal_force"),
    ("steering_wheel_angle_applied", "driver.steering_wheel_angle"),
    ("gate1_clearance", "track.gate1_clearance"), ("gate3_clearance", "track.gate3_clearance"),
    ("gate5_clearance", "track.gate5_clearance"), ("cones_hit", "track.cones_hit"),
    ("esc_active", "esc.esc_active"), ("tcs_active", "esc.tcs_active"), ("yaw_rate_ref", "esc.yaw_rate_ref"),
]


def internal_connections() -> list[tuple[str, str]]:
    c = [("driver.throttle", "powertrain.throttle"), ("driver.brake_pedal_force", "brake.pedal_force"),
         ("driver.steering_wheel_angle", "steering.steering_wheel_angle")]
    c += [(f"chassis.{q}", f"driver.{q}") for q in ("x", "y", "psi", "vx")]
    c += [("chassis.vx", "brake.vx"), ("chassis.vx", "steering.vx"), ("chassis.rack_force", "steering.rack_force")]
    c += [(f"chassis.omega_{w}", f"brake.omega_{w}") for w in WHEELS]
    c += [(f"chassis.omega_{w}", f"powertrain.omega_{w}") for w in ("rl", "rr")]
    c += [(f"steering.delta_{w}", f"chassis.delta_{w}") for w in ("fl", "fr")]
    c += [(f"brake.brake_torque_{w}", f"chassis.brake_torque_{w}") for w in WHEELS]
    c += [(f"powertrain.drive_torque_{w}", f"chassis.drive_torque_{w}") for w in WHEELS]
    c += [(f"powertrain.driveline_inertia_{w}", f"chassis.driveline_inertia_{w}") for w in ("rl", "rr")]
    c += [(f"chassis.corner_{q}_{w}", f"track.corner_{q}_{w}") for w in WHEELS for q in ("x", "y")]
    c += [(f"chassis.{q}", f"esc.{q}") for q in ("yaw_rate", "ay", "vx")] + [("steering.delta_mean", "esc.delta_mean")]
    c += [(f"chassis.omega_{w}", f"esc.omega_{w}") for w in WHEELS]
    c += [(f"esc.pressure_request_{w}", f"brake.esc_pressure_{w}") for w in WHEELS]
    c += [(f"esc.pressure_cap_{w}", f"brake.esc_pressure_cap_{w}") for w in WHEELS]
    c += [("esc.torque_reduction", "powertrain.torque_reduction"), ("brake.p_master", "esc.p_master")]
    return c


def _unit_xml(u: str, indent: str) -> str:
    spec = fmigen.UNITS[u]
    attrs = " ".join(f'{b}="{e}"' for b, e in zip(fmigen._BASE, spec[:8]) if e)
    if spec[8] != 1.0:
        attrs += f' factor="{spec[8]!r}"'
    return f'{indent}<ssc:Unit name="{u}"><ssc:BaseUnit {attrs}/></ssc:Unit>'


def inputs_ssv(specs: dict[str, list]) -> str:
    """Start values of the system inputs: the start values of the FMU inputs they feed
    (D selected, ABS on, dry road, pedals released, wheel straight)."""
    byname = {comp: {v.name: v for v in vs} for comp, vs in specs.items()}
    vs = []
    for name, typ, unit, desc, dst in ROOT_INPUTS:
        comp, var = dst.split(".")
        src = byname[comp][var]
        vs.append(fmigen.Var(name, src.type, "parameter", "fixed", src.start, src.unit, desc))
    return fmigen.ssv_xml("inputs", vs).replace(
        "<!-- generated by fmus/generate.py from the FMU specs: the FMU defaults, written out -->",
        "<!-- generated by fmus/generate.py: start values of the vehicle system's inputs -->")


VEHICLE_DESCRIPTION = ("compact rear-wheel-drive saloon on 205/55 R16 tyres: chassis, powertrain, brakes, steering "
                       "and a scenario driver")


def vehicle_ssd(specs: dict[str, list], *, system: str = "vehicle", fmu_suffix: str = "",
                note: str = "", description: str = VEHICLE_DESCRIPTION) -> str:
    """The vehicle system; component ``c`` is ``resources/<c><fmu_suffix>.fmu``."""
    byname = {comp: {v.name: v for v in vs} for comp, vs in specs.items()}
    conns = internal_connections()
    used: dict[str, set] = {comp: set() for comp in RATES}
    for a, b in conns:
        for sig in (a, b):
            comp, var = sig.split(".")
            used[comp].add(var)
    for _, _, _, _, dst in ROOT_INPUTS:
        comp, var = dst.split(".")
        used[comp].add(var)
    for _, src in ROOT_OUTPUTS:
        comp, var = src.split(".")
        used[comp].add(var)
    units = set()

    def connector(v, name=None, kind=None, indent="          "):
        kind = kind or v.causality
        unit = f' unit="{v.unit}"' if v.unit else ""
        if v.unit:
            units.add(v.unit)
        return (f'{indent}<ssd:Connector name="{name or v.name}" kind="{kind}">'
                f'<ssc:{v.type}{unit if v.type == "Real" else ""}/></ssd:Connector>')

    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<!-- generated by fmus/generate.py from the FMU specs and its connection table{note} -->',
           '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
           '  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
           f'  xmlns:rt="urn:rtcosim:ssp:1" version="1.0" name="{system}">',
           f'  <ssd:System name="{system}" description="{description}">',
           '    <ssd:Connectors>']
    for name, typ, unit, desc, dst in ROOT_INPUTS:
        comp, var = dst.split(".")
        out.append(connector(byname[comp][var], name, "input", "      "))
    for name, src in ROOT_OUTPUTS:
        comp, var = src.split(".")
        out.append(connector(byname[comp][var], name, "output", "      "))
    out += ['    </ssd:Connectors>',
            '    <ssd:ParameterBindings>',
            '      <ssd:ParameterBinding source="inputs.ssv"/>',
            '    </ssd:ParameterBindings>',
            '    <ssd:Elements>']
    for comp, rate in RATES.items():
        out.append(f'      <ssd:Component name="{comp}" type="application/x-fmu-sharedlibrary" '
                   f'source="resources/{comp}{fmu_suffix}.fmu">')
        out.append('        <ssd:Connectors>')
        for v in specs[comp]:
            if v.name in used[comp]:
                out.append(connector(v))
        out.append('        </ssd:Connectors>')
        out.append('        <ssd:ParameterBindings>')
        if comp == "chassis":
            out.append('          <ssd:ParameterBinding type="application/x-teimorbit" source="tyre_205_55R16.tir"/>')
        out.append(f'          <ssd:ParameterBinding source="{comp}.ssv"/>')
        out.append('        </ssd:ParameterBindings>')
        out.append('        <ssd:Annotations>')
        out.append(f'          <ssc:Annotation type="org.rtcosim"><rt:Component xmlns:rt="urn:rtcosim:ssp:1" '
                   f'rate="{rate}"/></ssc:Annotation>')
        out.append('        </ssd:Annotations>')
        out.append('      </ssd:Component>')
    out += ['    </ssd:Elements>', '    <ssd:Connections>']
    for name, typ, unit, desc, dst in ROOT_INPUTS:
        comp, var = dst.split(".")
        out.append(f'      <ssd:Connection startConnector="{name}" endElement="{comp}" endConnector="{var}"/>')
    for a, b in conns:
        (ca, va), (cb, vb) = a.split("."), b.split(".")
        out.append(f'      <ssd:Connection startElement="{ca}" startConnector="{va}" endElement="{cb}" '
                   f'endConnector="{vb}"/>')
    for name, src in ROOT_OUTPUTS:
        comp, var = src.split(".")
        out.append(f'      <ssd:Connection startElement="{comp}" startConnector="{var}" endConnector="{name}"/>')
    out += ['    </ssd:Connections>',
            '    <ssd:Annotations>',
            '      <ssc:Annotation type="org.rtcosim"><rt:Simulation xmlns:rt="urn:rtcosim:ssp:1" baseStep="0.001"/>'
            '</ssc:Annotation>',
            '    </ssd:Annotations>',
            '  </ssd:System>',
            '  <ssd:Units>']
    out += [_unit_xml(u, "    ") for u in sorted(units)]
    out += ['  </ssd:Units>',
            '  <ssd:DefaultExperiment startTime="0.0" stopTime="10.0"/>',
            '</ssd:SystemStructureDescription>']
    return "\n".join(out) + "\n"


BEGIN, END = "<!-- BEGIN VARIABLES (generated by fmus/generate.py) -->", "<!-- END VARIABLES -->"


def variables_markdown(variables: list) -> str:
    def fmt(v):
        if v.start is None:
            return ""
        if isinstance(v.start, bool):
            return "true" if v.start else "false"
        return f"{v.start:g}" if isinstance(v.start, float) else str(v.start)

    out = []
    for title, sel in (("Inputs", lambda v: v.causality == "input"),
                       ("Outputs", lambda v: v.causality == "output"),
                       ("Parameters", lambda v: v.causality == "parameter")):
        rows = [v for v in variables if sel(v)]
        if not rows:
            continue
        out += [f"### {title}", "", "| name | type | unit | default | description |", "|---|---|---|---|---|"]
        for v in rows:
            desc = v.description.replace("|", "/")
            out.append(f"| `{v.name}` | {v.type} | {v.unit or ''} | {fmt(v)} | {desc} |")
        out.append("")
    return "\n".join(out)


def readme_with_tables(path: Path, variables: list) -> str | None:
    if not path.exists():
        return None
    text = path.read_text()
    if BEGIN not in text or END not in text:
        return None
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + BEGIN + "\n\n" + variables_markdown(variables) + "\n" + END + tail


# ---------------------------------------------------------------- FMI 3.0 builds of the same sources

FMI3_SUFFIX = "_fmi3"  # fmus/<name>_fmi3/ is the FMI 3.0 build of fmus/<name>/ (build_tree builds it too)
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
VEHICLE_FMI3 = "vehicle_fmi3"


def fmi3_model_description_xml(model_identifier: str, description: str, variables: list, token: str,
                               step_size: float, stop_time: float = 10.0) -> str:
    """FMI 3.0 co-simulation model description of the same interface as the FMI 2.0 one:
    Real -> Float64, Integer -> Int32, Boolean -> Boolean with the same value references,
    units, start values and ranges, the FMI 2 GUID as instantiationToken, and the
    independent variable ``time`` (FMI 3 requires one) with the value reference after the
    last Boolean (fmi3_cs.c: VR_TIME). Outputs have no direct feedthrough."""
    vrs = fmigen.assign_value_references(variables)
    if "time" in vrs:
        raise ValueError(f"{model_identifier}: a variable named 'time' clashes with the FMI 3 independent variable")
    vr_time = len(variables)
    units = sorted({v.unit for v in variables if v.unit} | {"s"})
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<!-- generated by fmus/generate.py from spec.py: edit the spec, not this file -->',
           f'<fmiModelDescription fmiVersion="3.0" modelName="{model_identifier}" instantiationToken="{token}"',
           f'  description={quoteattr(description)}',
           '  generationTool="rtcosim generate.py" version="1.0" author="rtcosim" variableNamingConvention="flat">',
           f'  <CoSimulation modelIdentifier="{model_identifier}" needsExecutionTool="false"'
           ' canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true"'
           ' providesDirectionalDerivatives="false" providesAdjointDerivatives="false"'
           ' providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true"'
           ' maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false"'
           ' canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"'
           ' providesEvaluateDiscreteStates="false"/>',
           '  <UnitDefinitions>', *fmigen.unit_xml_lines(units), '  </UnitDefinitions>']
    out += [*fmigen.LOG_CATEGORIES_XML,
            f'  <DefaultExperiment startTime="0.0" stopTime="{stop_time!r}" stepSize="{step_size!r}"/>',
            '  <ModelVariables>',
            f'    <Float64 name="time" valueReference="{vr_time}" causality="independent" variability="continuous"'
            ' unit="s" description="simulation time"/>']
    outputs = []
    for v in variables:
        attrs = [f'name="{v.name}"', f'valueReference="{vrs[v.name]}"', f'causality="{v.causality}"',
                 f'variability="{v.variability}"']
        if v.causality == "output":
            attrs.append('initial="calculated"')
            outputs.append(vrs[v.name])
        if v.description:
            attrs.append(f"description={quoteattr(v.description)}")
        if v.start is not None:
            attrs.append(f'start="{fmigen._fmt(v.start)}"')
        if v.unit:
            attrs.append(f'unit="{v.unit}"')
        for bound in ("min", "max"):
            b = getattr(v, bound)
            if b is not None:
                attrs.append(f'{bound}="{fmigen._fmt(float(b) if v.type == "Real" else b)}"')
        out.append(f'    <{FMI3_TYPES[v.type]} {" ".join(attrs)}/>')
    out += ['  </ModelVariables>', '  <ModelStructure>']
    out += [f'    <Output valueReference="{vr}" dependencies=""/>' for vr in outputs]
    out += [f'    <InitialUnknown valueReference="{vr}"/>' for vr in outputs]
    out += ['  </ModelStructure>', '</fmiModelDescription>']
    return "\n".join(out) + "\n"


def build_json(name: str, fmi_layer: str, folder: str = ".") -> str:
    """build.json of an FMU built from fmus/<name>/sources with the layer common/<fmi_layer>,
    seen from fmus/<folder>/; model_vars.h is generated at build time from the model description
    (the FMI 2.0 one, fmus/<name>/modelDescription.xml, for both builds)."""
    sources = "sources" if folder == name else f"../{name}/sources"
    lines = ["{", f'  "sources": ["{sources}/*.c", "../common/{fmi_layer}"],']
    if folder != name:
        lines.append(f'  "include_dirs": ["{sources}", "../common"],')
    else:
        lines.append('  "include_dirs": ["../common"],')
    md = f"../{name}/modelDescription.xml"
    generate = [{"file": "model_vars.h", "command": ["python", "../common/fmigen.py", "vars-header", md],
                 "inputs": [md, "../common/fmigen.py"]}]
    lines += ['  "libraries": ["m"],', f'  "generate": {json.dumps(generate)}', "}"]
    return "\n".join(lines) + "\n"


def fmi3_build_json(name: str) -> str:
    return build_json(name, "fmi3_cs.c", f"{name}{FMI3_SUFFIX}")


def fmi3_readme(name: str, description: str, variables: list, token: str) -> str:
    return f"""# {name}: FMI 3.0 build

Generated by `fmus/generate.py` from `../{name}/spec.py`: edit the spec, not the files here.

The FMI 3.0 co-simulation build of the `{name}` FMU: the same C model sources
(`../{name}/sources/`) compiled with the FMI 3.0 layer `../common/fmi3_cs.c` in place of
`../common/fmi2_cs.c` (`build.json`). `orchestrator.fmubuild.build_tree()` (`rtcosim build`)
makes `build/fmus/{name}{FMI3_SUFFIX}.fmu` of it, beside the FMI 2.0 `build/fmus/{name}.fmu`.

The interface is the FMI 2.0 one: the same variables with the same value references, units,
start values and ranges (Real -> Float64, Integer -> Int32, Boolean -> Boolean), plus FMI 3's
independent variable `time` (value reference {len(variables)}); the instantiationToken is the
FMI 2.0 GUID, `{token}`.

The model: {description}. Its equations, inputs, outputs, parameters and limits are in
`../{name}/README.md`.
"""


def vehicle_fmi3_readme() -> str:
    return f"""# The example vehicle on the FMI 3.0 builds (SSP 1.0)

Generated by `fmus/generate.py`: the system of `../vehicle/` (same connectors, connections,
rates, base step, parameter sets and tyre file; the `.ssv` and `.tir` files here are copies
of those in `../vehicle/`) whose components are the FMI 3.0 builds of the same FMUs,
`resources/<name>{FMI3_SUFFIX}.fmu` (from `fmus/<name>{FMI3_SUFFIX}/`). The components keep their
names (`chassis`, `brake`, ...), so every signal, scenario and `--param` of the vehicle
works here unchanged, and a run gives the same results bit for bit
(`tests/test_vehicle_fmi3.py`):

    rtcosim build && rtcosim run ssp_configs/{VEHICLE_FMI3}.ssp --scenario ssp_configs/scenarios/double_lane_change.json --out vehicle_fmi3.csv

Edit the vehicle in `../vehicle/` (parameter sets) or in `fmus/generate.py`, then run
`python fmus/generate.py`.
"""


def expected_files() -> dict[Path, str]:
    files: dict[Path, str] = {}
    specs = {}
    for spec_path in sorted(HERE.glob("*/spec.py")):
        name = spec_path.parent.name
        mod = load_spec(name)
        variables = mod.variables()
        specs[name] = variables
        for rel, text in fmigen.render(name, mod.DESCRIPTION, variables, mod.STEP).items():
            files[spec_path.parent / rel] = text
        readme = readme_with_tables(spec_path.parent / "README.md", variables)
        if readme is not None:
            files[spec_path.parent / "README.md"] = readme
        if name in SSV:
            tyre = set()
            if hasattr(mod, "tyre_parameters"):
                tyre = {v.name for v in mod.tyre_parameters()}
            names = [v.name for v in variables if v.causality == "parameter" and v.name not in tyre
                     and not getattr(mod, "SSV_SKIP", set()).__contains__(v.name)]
            files[ROOT / "ssp_configs" / "vehicle" / f"{name}.ssv"] = fmigen.ssv_xml(name, variables, names)
        # the FMI 3.0 build of the same sources
        token = fmigen.make_guid(name, variables)
        fmi3_dir = HERE / f"{name}{FMI3_SUFFIX}"
        files[fmi3_dir / "modelDescription.xml"] = fmi3_model_description_xml(name, mod.DESCRIPTION, variables,
                                                                              token, mod.STEP)
        files[spec_path.parent / "build.json"] = build_json(name, "fmi2_cs.c", name)
        files[fmi3_dir / "build.json"] = fmi3_build_json(name)
        files[fmi3_dir / "README.md"] = fmi3_readme(name, mod.DESCRIPTION, variables, token)
    if set(RATES) <= set(specs):
        vehicle, vehicle3 = ROOT / "ssp_configs" / "vehicle", ROOT / "ssp_configs" / VEHICLE_FMI3
        files[vehicle / "SystemStructure.ssd"] = vehicle_ssd(specs)
        files[vehicle / "inputs.ssv"] = inputs_ssv(specs)
        # the same system on the FMI 3.0 builds, with copies of the vehicle's data files
        files[vehicle3 / "SystemStructure.ssd"] = vehicle_ssd(
            specs, system=VEHICLE_FMI3, fmu_suffix=FMI3_SUFFIX, note=": the FMI 3.0 builds of the FMUs",
            description=VEHICLE_DESCRIPTION + " (FMI 3.0 builds of the FMUs)")
        for path in sorted(files):
            if path.parent == vehicle and path.suffix == ".ssv":
                files[vehicle3 / path.name] = files[path]
        for tir in sorted(vehicle.glob("*.tir")):
            files[vehicle3 / tir.name] = tir.read_text()
        files[vehicle3 / "README.md"] = vehicle_fmi3_readme()
    return files


def main(argv: list[str]) -> int:
    check = "--check" in argv
    stale = []
    for path, text in expected_files().items():
        if path.exists() and path.read_text() == text:
            continue
        stale.append(path)
        if not check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    for p in stale:
        print(("stale: " if check else "wrote: ") + str(p.relative_to(ROOT)))
    return 1 if (check and stale) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
