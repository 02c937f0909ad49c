"""Generate an FMU's interface files from one Python variable list.

Each ``fmus/<name>/spec.py`` lists its variables with the helpers below. From it come

* ``modelDescription.xml`` (FMI 2.0 co-simulation, ModelStructure derived from the
  causalities: every output is computed from the model state at the end of a step,
  so outputs have no direct feedthrough, ``dependencies=""``), written by
  ``python fmus/generate.py`` (or the spec's :func:`write_interface`) and committed; the
  test suite checks that the committed files are what the specs generate;
* ``model_vars.h``: value-reference macros (``R_<name>``, ``I_<name>``, ``B_<name>``),
  start values and causality classes for the FMI layers in ``fmus/common/``. It is made
  at build time from the committed modelDescription.xml, never committed: each FMU's
  ``build.json`` runs ``python ../common/fmigen.py vars-header ../<name>/modelDescription.xml``
  (see ``orchestrator.fmubuild``), which prints it.

Value references are unique over all types: Reals 0..NR-1, Integers from NR,
Booleans from NR+NI.
"""
from __future__ import annotations

import importlib.util
import json
import math
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

# unit name -> (kg, m, s, A, K, mol, cd, rad, factor, offset)
UNITS: dict[str, tuple] = {
    "m": (0, 1, 0, 0, 0, 0, 0, 0, 1.0, 0.0),
    "m/s": (0, 1, -1, 0, 0, 0, 0, 0, 1.0, 0.0),
    "m/s2": (0, 1, -2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "m2": (0, 2, 0, 0, 0, 0, 0, 0, 1.0, 0.0),
    "m3": (0, 3, 0, 0, 0, 0, 0, 0, 1.0, 0.0),
    "s": (0, 0, 1, 0, 0, 0, 0, 0, 1.0, 0.0),
    "1/s": (0, 0, -1, 0, 0, 0, 0, 0, 1.0, 0.0),
    "kg": (1, 0, 0, 0, 0, 0, 0, 0, 1.0, 0.0),
    "kg.m2": (1, 2, 0, 0, 0, 0, 0, 0, 1.0, 0.0),
    "kg/m3": (1, -3, 0, 0, 0, 0, 0, 0, 1.0, 0.0),
    "N": (1, 1, -2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "N/m": (1, 0, -2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "N.s/m": (1, 0, -1, 0, 0, 0, 0, 0, 1.0, 0.0),
    "N.m": (1, 2, -2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "N.m/rad": (1, 2, -2, 0, 0, 0, 0, -1, 1.0, 0.0),
    "N.m.s/rad": (1, 2, -1, 0, 0, 0, 0, -1, 1.0, 0.0),
    "N/rad": (1, 1, -2, 0, 0, 0, 0, -1, 1.0, 0.0),
    "J": (1, 2, -2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "W": (1, 2, -3, 0, 0, 0, 0, 0, 1.0, 0.0),
    "Pa": (1, -1, -2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "bar": (1, -1, -2, 0, 0, 0, 0, 0, 1.0e5, 0.0),
    "bar/s": (1, -1, -3, 0, 0, 0, 0, 0, 1.0e5, 0.0),
    "m3/Pa": (-1, 4, 2, 0, 0, 0, 0, 0, 1.0, 0.0),
    "rad": (0, 0, 0, 0, 0, 0, 0, 1, 1.0, 0.0),
    "rad/s": (0, 0, -1, 0, 0, 0, 0, 1, 1.0, 0.0),
    "rad/s2": (0, 0, -2, 0, 0, 0, 0, 1, 1.0, 0.0),
    "rad/m": (0, -1, 0, 0, 0, 0, 0, 1, 1.0, 0.0),
    "m/rad": (0, 1, 0, 0, 0, 0, 0, -1, 1.0, 0.0),
    "rpm": (0, 0, -1, 0, 0, 0, 0, 1, 2.0 * math.pi / 60.0, 0.0),
    "g": (1, 0, 0, 0, 0, 0, 0, 0, 1.0e-3, 0.0),
    "g/s": (1, 0, -1, 0, 0, 0, 0, 0, 1.0e-3, 0.0),
    "g/kWh": (1, -2, 2, 0, 0, 0, 0, 0, 1.0e-3 / 3.6e6, 0.0),
    "km/h": (0, 1, -1, 0, 0, 0, 0, 0, 1.0 / 3.6, 0.0),
    "rad.s2/m": (0, -1, 2, 0, 0, 0, 0, 1, 1.0, 0.0),
    "bar.s/rad": (1, -1, -1, 0, 0, 0, 0, -1, 1.0e5, 0.0),
    "bar.s2/rad": (1, -1, 0, 0, 0, 0, 0, -1, 1.0e5, 0.0),
    "1/rad": (0, 0, 0, 0, 0, 0, 0, -1, 1.0, 0.0),
    "s/rad": (0, 0, 1, 0, 0, 0, 0, -1, 1.0, 0.0),
    "rad/N": (-1, -1, 2, 0, 0, 0, 0, 1, 1.0, 0.0),
    "rad/(N.m)": (-1, -2, 2, 0, 0, 0, 0, 1, 1.0, 0.0),
}
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

KIND = {"fixed": 0, "tunable": 1, "input": 2, "output": 3, "local": 4}


@dataclass
class Var:
    name: str
    type: str  # Real | Integer | Boolean
    causality: str  # parameter | input | output
    variability: str  # fixed | tunable | continuous | discrete
    start: object = None
    unit: str | None = None
    description: str = ""
    min: float | None = None
    max: float | None = None

    @property
    def kind(self) -> int:
        if self.causality == "parameter":
            return KIND[self.variability]
        return KIND[self.causality]


def P(name, start, unit=None, desc="", min=None, max=None, tunable=False) -> Var:
    """Real parameter."""
    return Var(name, "Real", "parameter", "tunable" if tunable else "fixed", float(start), unit, desc, min, max)


def PI(name, start, desc="", min=None, max=None) -> Var:
    return Var(name, "Integer", "parameter", "fixed", int(start), None, desc, min, max)


def PB(name, start, desc="") -> Var:
    return Var(name, "Boolean", "parameter", "fixed", bool(start), None, desc)


def IN(name, start, unit=None, desc="", min=None, max=None) -> Var:
    return Var(name, "Real", "input", "continuous", float(start), unit, desc, min, max)


def INI(name, start, desc="", min=None, max=None) -> Var:
    return Var(name, "Integer", "input", "discrete", int(start), None, desc, min, max)


def INB(name, start, desc="") -> Var:
    return Var(name, "Boolean", "input", "discrete", bool(start), None, desc)


def OUT(name, unit=None, desc="") -> Var:
    return Var(name, "Real", "output", "continuous", None, unit, desc)


def OUTI(name, desc="") -> Var:
    return Var(name, "Integer", "output", "discrete", None, None, desc)


def OUTB(name, desc="") -> Var:
    return Var(name, "Boolean", "output", "discrete", None, None, desc)


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def _c_double(v: float) -> str:
    s = repr(float(v))
    return s if ("." in s or "e" in s or "inf" in s or "nan" in s) else s + ".0"


def assign_value_references(variables: list[Var]) -> dict[str, int]:
    names = [v.name for v in variables]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"duplicate variable names: {sorted(dup)}")
    vrs: dict[str, int] = {}
    n = 0
    for t in ("Real", "Integer", "Boolean"):
        for v in variables:
            if v.type == t:
                vrs[v.name] = n
                n += 1
    return vrs


def unit_xml_lines(units) -> list[str]:
    """The ``<Unit>`` elements of these unit names, in their order (FMI 2.0 and 3.0 alike)."""
    lines = []
    for u in units:
        if u not in UNITS:
            raise ValueError(f"unit {u!r} is not in fmigen.UNITS")
        spec = UNITS[u]
        attrs = " ".join(f'{b}="{e}"' for b, e in zip(_BASE, spec[:8]) if e)
        if spec[8] != 1.0:
            attrs += f' factor="{spec[8]!r}"'
        if spec[9] != 0.0:
            attrs += f' offset="{spec[9]!r}"'
        lines.append(f'    <Unit name="{u}"><BaseUnit {attrs}/></Unit>')
    return lines


#: the log categories of every vehicle FMU (fmu_log's categories), FMI 2.0 and 3.0 alike
LOG_CATEGORIES_XML = [
    '  <LogCategories>',
    '    <Category name="logStatusWarning" description="warnings"/>',
    '    <Category name="logStatusError" description="errors, e.g. invalid parameters"/>',
    '    <Category name="logEvents" description="discrete events (gear shifts, ABS state changes)"/>',
    '    <Category name="logAll" description="everything"/>',
    '  </LogCategories>',
]


def model_description_xml(model_identifier: str, description: str, variables: list[Var],
                          guid: str, step_size: float, stop_time: float = 10.0) -> str:
    vrs = assign_value_references(variables)
    used_units = sorted({v.unit for v in variables if v.unit})
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<!-- generated by fmus/common/fmigen.py from spec.py: edit the spec, not this file -->',
           f'<fmiModelDescription fmiVersion="2.0" modelName="{model_identifier}" guid="{guid}"',
           f'  description={quoteattr(description)}',
           '  generationTool="rtcosim fmigen" version="1.0" author="rtcosim"',
           '  variableNamingConvention="flat" numberOfEventIndicators="0">',
           f'  <CoSimulation modelIdentifier="{model_identifier}" needsExecutionTool="false"'
           ' canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false"'
           ' maxOutputDerivativeOrder="0" canRunAsynchronuously="false"'
           ' canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"'
           ' canGetAndSetFMUstate="true" canSerializeFMUstate="true"'
           ' providesDirectionalDerivative="false"/>']
    if used_units:
        out += ['  <UnitDefinitions>', *unit_xml_lines(used_units), '  </UnitDefinitions>']
    out += [*LOG_CATEGORIES_XML,
            f'  <DefaultExperiment startTime="0.0" stopTime="{stop_time!r}" stepSize="{step_size!r}"/>',
            '  <ModelVariables>']
    outputs = []
    for i, v in enumerate(variables, start=1):
        out.append(f'    <!-- {i} -->')
        attrs = (f'name="{v.name}" valueReference="{vrs[v.name]}" causality="{v.causality}" '
                 f'variability="{v.variability}"')
        if v.causality == "output":
            attrs += ' initial="calculated"'
            outputs.append(i)
        if v.description:
            attrs += f" description={quoteattr(v.description)}"
        t = []
        if v.start is not None:
            t.append(f'start="{_fmt(v.start)}"')
        if v.unit:
            t.append(f'unit="{v.unit}"')
        if v.min is not None:
            t.append(f'min="{_fmt(v.min if v.type != "Real" else float(v.min))}"')
        if v.max is not None:
            t.append(f'max="{_fmt(v.max if v.type != "Real" else float(v.max))}"')
        out.append(f'    <ScalarVariable {attrs}>')
        out.append(f'      <{v.type} {" ".join(t)}/>' if t else f'      <{v.type}/>')
        out.append('    </ScalarVariable>')
    out.append('  </ModelVariables>')
    out.append('  <ModelStructure>')
    if outputs:
        out.append('    <Outputs>')
        out += [f'      <Unknown index="{i}" dependencies=""/>' for i in outputs]
        out.append('    </Outputs>')
        out.append('    <InitialUnknowns>')
        out += [f'      <Unknown index="{i}"/>' for i in outputs]
        out.append('    </InitialUnknowns>')
    out.append('  </ModelStructure>')
    out.append('</fmiModelDescription>')
    return "\n".join(out) + "\n"


def vars_header(model_identifier: str, variables: list[Var], guid: str) -> str:
    vrs = assign_value_references(variables)
    by = {t: [v for v in variables if v.type == t] for t in ("Real", "Integer", "Boolean")}
    nr, ni, nb = (len(by[t]) for t in ("Real", "Integer", "Boolean"))
    h = ["/* generated by fmus/common/fmigen.py from spec.py: edit the spec, not this file */",
         "#ifndef MODEL_VARS_H", "#define MODEL_VARS_H", "",
         f'#define MODEL_IDENTIFIER_STR "{model_identifier}"',
         f'#define MODEL_GUID "{guid}"',
         f"#define N_REAL {nr}", f"#define N_INTEGER {ni}", f"#define N_BOOLEAN {nb}",
         f"#define VR_INTEGER_BASE {nr}", f"#define VR_BOOLEAN_BASE {nr + ni}",
         "#define N_INTEGER_ALLOC (N_INTEGER > 0 ? N_INTEGER : 1)",
         "#define N_BOOLEAN_ALLOC (N_BOOLEAN > 0 ? N_BOOLEAN : 1)",
         "", "/* variable kinds */",
         "#define KIND_FIXED 0", "#define KIND_TUNABLE 1", "#define KIND_INPUT 2",
         "#define KIND_OUTPUT 3", "#define KIND_LOCAL 4", ""]
    prefix = {"Real": "R", "Integer": "I", "Boolean": "B"}
    base = {"Real": 0, "Integer": nr, "Boolean": nr + ni}
    for t in ("Real", "Integer", "Boolean"):
        h.append(f"/* {t} variables: index into d.{prefix[t].lower()}[], value reference = index + {base[t]} */")
        for k, v in enumerate(by[t]):
            assert vrs[v.name] == base[t] + k
            u = f" [{v.unit}]" if v.unit else ""
            h.append(f"#define {prefix[t]}_{v.name} {k} /* {v.causality}{u} */")
        h.append("")

    def arr(ctype, name, items, n_alloc):
        items = list(items) or ["0"]
        h.append(f"static const {ctype} {name}[{n_alloc}] = {{")
        for i in range(0, len(items), 6):
            h.append("    " + ", ".join(items[i:i + 6]) + ",")
        h.append("};")

    arr("double", "REAL_START", [_c_double(v.start if v.start is not None else 0.0) for v in by["Real"]], "N_REAL")
    arr("int", "REAL_KIND", [str(v.kind) for v in by["Real"]], "N_REAL")
    arr("char *const", "REAL_NAME", [f'"{v.name}"' for v in by["Real"]], "N_REAL")
    arr("int", "INTEGER_START", [str(int(v.start or 0)) for v in by["Integer"]], "N_INTEGER_ALLOC")
    arr("int", "INTEGER_KIND", [str(v.kind) for v in by["Integer"]], "N_INTEGER_ALLOC")
    arr("char *const", "INTEGER_NAME", [f'"{v.name}"' for v in by["Integer"]] or ['""'], "N_INTEGER_ALLOC")
    arr("int", "BOOLEAN_START", [str(int(bool(v.start))) for v in by["Boolean"]], "N_BOOLEAN_ALLOC")
    arr("int", "BOOLEAN_KIND", [str(v.kind) for v in by["Boolean"]], "N_BOOLEAN_ALLOC")
    arr("char *const", "BOOLEAN_NAME", [f'"{v.name}"' for v in by["Boolean"]] or ['""'], "N_BOOLEAN_ALLOC")
    h += ["", "#endif", ""]
    return "\n".join(h)


def make_guid(model_identifier: str, variables: list[Var]) -> str:
    sig = json.dumps([model_identifier] + [[v.name, v.type, v.causality, v.variability, v.unit]
                                            for v in variables])
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "urn:rtcosim:fmu:" + sig)) + "}"


def render(model_identifier: str, description: str, variables: list[Var],
           step_size: float) -> dict[str, str]:
    """The committed file contents (relative path -> text) for one FMU folder."""
    guid = make_guid(model_identifier, variables)
    return {
        "modelDescription.xml": model_description_xml(model_identifier, description, variables, guid, step_size),
    }


def load_spec(path: str | Path, module_name: str | None = None):
    """The module of a ``fmus/<name>/spec.py`` (its own, not on ``sys.modules``)."""
    path = Path(path).resolve()
    spec = importlib.util.spec_from_file_location(module_name or f"rtcosim_spec_{path.parent.name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def model_description_variables(md_path: str | Path) -> tuple[str, str, list[Var]]:
    """``(model identifier, GUID, variables)`` read back from an FMI 2.0 modelDescription.xml
    that :func:`model_description_xml` wrote (name, type, causality, variability, start, unit)."""
    from xml.etree import ElementTree

    root = ElementTree.parse(md_path).getroot()
    parse = {"Real": float, "Integer": int, "Boolean": lambda text: text == "true"}
    variables = []
    for sv in root.iter("ScalarVariable"):
        (typed,) = list(sv)
        start = typed.get("start")
        variables.append(Var(sv.get("name"), typed.tag, sv.get("causality"), sv.get("variability"),
                             None if start is None else parse[typed.tag](start), typed.get("unit")))
    return root.find("CoSimulation").get("modelIdentifier"), root.get("guid"), variables


def model_description_vars_header(md_path: str | Path) -> str:
    """``model_vars.h`` of the FMU described by ``md_path``: the C view of its variables (so
    the build needs no spec, and the model description is the header's only input)."""
    model_identifier, guid, variables = model_description_variables(md_path)
    return vars_header(model_identifier, variables, guid)


def write_interface(folder: str | Path, model_identifier: str, description: str,
                    variables: list[Var], step_size: float) -> list[Path]:
    folder = Path(folder)
    written = []
    for rel, text in render(model_identifier, description, variables, step_size).items():
        p = folder / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        if not p.exists() or p.read_text() != text:
            p.write_text(text)
        written.append(p)
    return written


def ssv_xml(name: str, variables: list[Var], names: list[str] | None = None) -> str:
    """An SSP 1.0 parameter set (.ssv) holding the start values of the named parameters
    (all parameters when ``names`` is None)."""
    sel = [v for v in variables if v.causality == "parameter" and (names is None or v.name in names)]
    units = sorted({v.unit for v in sel if v.unit})
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<!-- generated by fmus/generate.py from the FMU specs: the FMU defaults, written out -->',
           '<ssv:ParameterSet xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
           '  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"',
           f'  version="1.0" name="{name}">',
           '  <ssv:Parameters>']
    for v in sel:
        if v.type == "Real":
            u = f' unit="{v.unit}"' if v.unit else ""
            out.append(f'    <ssv:Parameter name="{v.name}"><ssv:Real value="{v.start!r}"{u}/></ssv:Parameter>')
        elif v.type == "Integer":
            out.append(f'    <ssv:Parameter name="{v.name}"><ssv:Integer value="{int(v.start)}"/></ssv:Parameter>')
        else:
            out.append(f'    <ssv:Parameter name="{v.name}"><ssv:Boolean value="{_fmt(v.start)}"/></ssv:Parameter>')
    out.append('  </ssv:Parameters>')
    if units:
        out.append('  <ssv:Units>')
        for u in units:
            spec = UNITS[u]
            attrs = " ".join(f'{b}="{e}"' for b, e in zip(_BASE, spec[:8]) if e)
            if spec[8] != 1.0:
                attrs += f' factor="{spec[8]!r}"'
            out.append(f'    <ssc:Unit name="{u}"><ssc:BaseUnit {attrs}/></ssc:Unit>')
        out.append('  </ssv:Units>')
    out.append('</ssv:ParameterSet>')
    return "\n".join(out) + "\n"


def read_tir(path: str | Path, *, with_comments: bool = False) -> dict:
    """Read a TeimOrbit .tir file: {KEY: value} for every ``KEY = value`` line
    (numbers as float, quoted strings as str). Text after ``$`` is a comment; with
    ``with_comments`` the values are (value, section, comment) tuples."""
    values: dict = {}
    section = ""
    for raw in Path(path).read_text().splitlines():
        line, _, comment = raw.partition("$")
        line = line.strip()
        if line.startswith("["):
            section = line.strip("[] ")
            continue
        if not line or line.startswith("!") or "=" not in line:
            continue
        key, val = (s.strip() for s in line.split("=", 1))
        if val.startswith("'"):
            v: object = val.strip("'")
        else:
            try:
                v = float(val)
            except ValueError:
                v = val
        values[key] = (v, section, comment.strip()) if with_comments else v
    return values


def main(argv: list[str]) -> int:
    """``fmigen.py vars-header fmus/<name>/modelDescription.xml``: print the FMU's model_vars.h
    (a build step: build.json's ``generate``)."""
    if len(argv) != 2 or argv[0] != "vars-header":
        print("usage: fmigen.py vars-header fmus/<name>/modelDescription.xml", file=sys.stderr)
        return 2
    if not Path(argv[1]).is_file():
        print(f"{argv[1]}: no such file; name an fmus/<name>/modelDescription.xml", file=sys.stderr)
        return 2
    sys.stdout.write(model_description_vars_header(argv[1]))
    return 0


if __name__ == "__main__":
    # the specs import this file as ``fmigen``: run that module's main, so there is one copy
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import fmigen

    sys.exit(fmigen.main(sys.argv[1:]))
