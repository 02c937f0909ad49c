"""Just enough of an FMU's modelDescription.xml for the OSP reader: the model name and,
per variable, its causality and type (FMI 2.0 and 3.0).

libcosim decides the direction of an OSP VariableConnection from the FMU's own
causalities, so the OSP reader needs them; the SSP reader does not (SSD connectors say
their kind themselves).
"""
from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass

from lxml import etree

from .xmlutil import split_tag

MAX_MODEL_DESCRIPTION_BYTES = 64 * 1024 * 1024

_FMI3_TYPES = {"Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
               "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer",
               "UInt64": "Integer", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration",
               "Binary": "Binary"}
_FMI2_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")


@dataclass(frozen=True)
class FmuVariable:
    name: str
    causality: str
    type: str | None


@dataclass(frozen=True)
class FmuInfo:
    model_name: str
    fmi_version: str
    variables: dict[str, FmuVariable]
    # <DefaultExperiment>: (startTime, stopTime, stepSize), each None when absent
    default_experiment: tuple[float | None, float | None, float | None] = (None, None, None)


def read_fmu_info(path: str) -> FmuInfo | str:
    """The FmuInfo of the FMU at ``path``, or a one-line reason why it cannot be read."""
    try:
        with zipfile.ZipFile(path) as zf:
            try:
                info = zf.getinfo("modelDescription.xml")
            except KeyError:
                return "it has no modelDescription.xml"
            if info.file_size > MAX_MODEL_DESCRIPTION_BYTES:
                return "its modelDescription.xml is too large"
            data = zf.read(info)
    except (zipfile.BadZipFile, OSError) as e:
        return f"it is not a readable zip archive ({e})"
    try:
        parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=True)
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as e:
        return f"its modelDescription.xml is not well-formed ({e})"
    version = root.get("fmiVersion", "")
    variables: dict[str, FmuVariable] = {}
    mv = None
    for c in root:
        if isinstance(c.tag, str) and split_tag(c.tag)[1] == "ModelVariables":
            mv = c
            break
    if mv is not None:
        for v in mv:
            if not isinstance(v.tag, str):
                continue
            tag = split_tag(v.tag)[1]
            name = v.get("name")
            if name is None:
                continue
            if tag == "ScalarVariable":  # FMI 1.0 / 2.0
                vtype = None
                for t in v:
                    if isinstance(t.tag, str) and split_tag(t.tag)[1] in _FMI2_TYPES:
                        vtype = split_tag(t.tag)[1]
                        break
                causality = v.get("causality", "local")
                if version.startswith("1"):
                    causality = {"internal": "local", "none": "local"}.get(causality, causality)
                    if v.get("variability") == "parameter" and causality == "input":
                        causality = "parameter"
                variables[name] = FmuVariable(name, causality, vtype)
            elif tag in _FMI3_TYPES or tag == "Clock":
                variables[name] = FmuVariable(name, v.get("causality", "local"), _FMI3_TYPES.get(tag))
    experiment: tuple[float | None, float | None, float | None] = (None, None, None)
    for c in root:
        if isinstance(c.tag, str) and split_tag(c.tag)[1] == "DefaultExperiment":
            try:
                experiment = tuple(float(c.get(k)) if c.get(k) not in (None, "") else None  # type: ignore[assignment]
                                   for k in ("startTime", "stopTime", "stepSize"))
            except ValueError as e:
                return f"its DefaultExperiment has a time that is not a number ({e})"
            bad = [f"{k}={c.get(k)!r}" for k, x in zip(("startTime", "stopTime", "stepSize"), experiment)
                   if x is not None and not math.isfinite(x)]
            if bad:
                return f"its DefaultExperiment has a time that is not finite ({', '.join(bad)})"
    return FmuInfo(model_name=root.get("modelName", ""), fmi_version=version, variables=variables,
                   default_experiment=experiment)
