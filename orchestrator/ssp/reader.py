"""Reader of system descriptions: identifies the input and runs the readers in order.

Entry points are :func:`orchestrator.ssp.load_system` / :func:`orchestrator.ssp.open_system`
(in ``__init__``); :func:`load_into` does the work for one path and a workspace.
Who owns what, in the order it runs:

1. this module identifies the input (archive, SSD, OspSystemStructure.xml; a folder
   holding one; a bare .fmu becomes a one-component system, :mod:`.bare`); :mod:`.sources` (with :mod:`.archive`) extracts archives safely,
   names files in messages, resolves URIs and reads every XML file once, validated
   (:mod:`.xmlutil`, :mod:`.structure`);
2. an OspSystemStructure.xml goes to :mod:`.osp`, which returns the system itself;
3. an SSD goes to :mod:`.ssd`: the system tree (:mod:`.tree`) with components,
   referenced .ssd/.ssp, connectors, annotations (this project's ``org.rtcosim``, the
   OSP ones through :mod:`.ospannotations`); units and enumerations into one table
   per system (:mod:`.definitions`);
4. :mod:`.flatten` orients the connections by connector kind and flattens them through
   nested systems' connectors, linear transformations composed (:mod:`.transform`);
5. :mod:`.bindings` applies the parameter bindings (SSV, SSM, data files) in SSP
   precedence order;
6. this module assembles the frozen :class:`~.model.SystemStructure`.

Every problem found by any of them is collected in the load's one Problems; at the
end they are raised together as one ValidationError.
"""
from __future__ import annotations

import os
import posixpath

from ..errors import ValidationError
from .archive import Workspace
from .bare import bare_fmu_system
from .bindings import bind_parameters
from .definitions import Definitions
from .flatten import flatten
from .model import Component, SystemStructure
from .osp import read_osp
from .sources import SourceFiles, is_zip
from .ssd import DEFAULT_SSD, SsdReader, is_ssd
from .xmlutil import OSP_SS_NS, XmlDoc, fmt_list, label, split_tag

__all__ = ["load_into"]


def load_into(path: str | os.PathLike[str], workspace: Workspace, *, allow_external: bool = False) -> SystemStructure:
    """Load the system description at ``path``; extraction folders go into ``workspace``.
    ``allow_external``: a package (.ssp) may reference files outside itself."""
    files = SourceFiles(os.fspath(path), workspace, allow_external=allow_external)
    p = files.user_path
    if not os.path.exists(p):
        raise ValidationError([f"{p}: file: does not exist; give the path of an .ssp, .ssd, "
                               "OspSystemStructure.xml or .fmu file"])
    if os.path.isdir(p):
        p = _pick_in_folder(p)
    shown = files.user_path if p == files.user_path else files.display(p)
    if p.lower().endswith(".fmu") and os.path.isfile(p):
        return bare_fmu_system(p, shown)  # a bare FMU: a system of one component, made on the fly
    if is_zip(p):
        return _load_archive(files, p, shown)
    if p.lower().endswith(".ssp"):
        raise ValidationError([f"{shown}: archive: is not a zip archive; give an .ssp made by a zip tool, "
                               "an .ssd file or an OspSystemStructure.xml"])
    doc = files.read_xml(p, display=shown)
    if doc is None:
        raise ValidationError(files.problems.items)
    ns, local = split_tag(doc.root.tag)
    if ns == OSP_SS_NS or local == "OspSystemStructure":
        return read_osp(doc, files)
    if is_ssd(doc):
        return _load_ssd(files, doc)
    raise ValidationError([f"{doc.at(doc.root)}: {label(doc.root.tag)}: is neither an SSP "
                           "ssd:SystemStructureDescription nor a libcosim OspSystemStructure; give an .ssp, "
                           ".ssd or OspSystemStructure.xml file"])


def _pick_in_folder(folder: str) -> str:
    for name in (DEFAULT_SSD, "OspSystemStructure.xml"):
        cand = os.path.join(folder, name)
        if os.path.isfile(cand):
            return cand
    ssps = sorted(f for f in os.listdir(folder) if f.endswith(".ssp"))
    if len(ssps) == 1:
        return os.path.join(folder, ssps[0])
    raise ValidationError([f"{folder}: folder: holds no {DEFAULT_SSD} or OspSystemStructure.xml"
                           + (f" and {len(ssps)} .ssp files" if ssps else "")
                           + "; give the path of the system description file itself"])


def _load_archive(files: SourceFiles, path: str, display: str) -> SystemStructure:
    dest = files.extract(path, display)
    ssd = os.path.join(dest, DEFAULT_SSD)
    if not os.path.isfile(ssd):
        found = sorted(posixpath.relpath(os.path.join(r, f).replace(os.sep, "/"), dest.replace(os.sep, "/"))
                       for r, _, fs in os.walk(dest) for f in fs if f.endswith(".ssd"))
        raise ValidationError([f"{display}: archive: has no {DEFAULT_SSD} at its top level (found .ssd files: "
                               f"{fmt_list(found)}); put the system description there as the SSP standard asks"])
    doc = files.read_xml(ssd, confine=dest)
    if doc is None:
        raise ValidationError(files.problems.items)
    if not is_ssd(doc):
        raise ValidationError([f"{doc.at(doc.root)}: {label(doc.root.tag)}: is not an "
                               "ssd:SystemStructureDescription; fix the root element of the .ssd file"])
    return _load_ssd(files, doc)


def _load_ssd(files: SourceFiles, doc: XmlDoc) -> SystemStructure:
    defs = Definitions(files.problems)
    ssd = SsdReader(files, defs)
    tree = ssd.read(doc)
    wiring = flatten(tree.root, files.problems, defs)
    bound = bind_parameters(tree.root, files, defs, wiring)
    start_time, stop_time, base_step = ssd.experiment(doc)
    if files.problems:
        raise ValidationError(files.problems.items)
    root = tree.root
    components = tuple(Component(
        name=n.path, source=n.source or "", connectors=tuple(c.model() for c in n.connectors.values()),
        parameters=tuple(bound.comp_params.get(n.path, ())), data_bindings=tuple(bound.comp_data.get(n.path, ())),
        rate=n.rate, step_size=n.step_size, worker=n.worker, host=n.host, where=n.where,
        implementation=n.implementation, solver=n.solver) for n in tree.components)
    version = doc.version.split("-")[0]
    if version.count(".") == 0:
        version += ".0"
    return SystemStructure(
        name=doc.root.get("name") or root.name, file=files.user_path, ssp_version=".".join(version.split(".")[:2]),
        components=components, connections=tuple(wiring.connections),
        connectors=tuple(c.model() for c in root.connectors.values()),
        units=tuple(u for u, _ in defs.units.values()), start_time=start_time, stop_time=stop_time,
        base_step=base_step, system_parameters=tuple(bound.system_params),
        enumerations=tuple(e for e, _ in defs.enums.values()), data_bindings=tuple(bound.system_data),
        warnings=tuple(files.problems.warnings), io_mapping=ssd.io_mapping)
