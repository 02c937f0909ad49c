"""The files of one load: naming them in messages, resolving URIs, reading each XML file once.

Owner of everything that touches a path or a file on behalf of the readers:

* :class:`SourceFiles` holds the load's :class:`~.xmlutil.Problems` (shared by every
  reader), the :class:`~.archive.Workspace` extraction folders go into, and the cache
  of parsed documents. Its public methods are the interface the SSD reader
  (:mod:`.ssd`), the parameter binding (:mod:`.bindings`) and the OSP reader
  (:mod:`.osp`) use: :meth:`~SourceFiles.display`, :meth:`~SourceFiles.read_xml`,
  :meth:`~SourceFiles.resolve_uri`, :meth:`~SourceFiles.extract`,
  :meth:`~SourceFiles.read_fmu_member`.
* helpers identifying the input: :func:`is_zip`, :func:`fmu_exists`.

Archive extraction itself (checks, limits, temporary folders) is :mod:`.archive`;
this module calls it and records the extracted folder so that files inside it are
shown as ``package.ssp!member``.
"""
from __future__ import annotations

import os
import zipfile
from urllib.parse import unquote, urlsplit
from urllib.request import url2pathname

from lxml import etree

from .archive import Workspace, extract_archive
from .structure import validate
from .xmlutil import SSD_NS, SSM_NS, SSV_NS, Problems, XmlDoc, label, parse_file, split_tag

__all__ = ["SourceFiles", "is_zip", "fmu_exists", "MAX_FMU_MEMBER_BYTES"]

#: Largest file read out of an FMU (sourceBase="component").
MAX_FMU_MEMBER_BYTES = 256 * 1024 * 1024


class SourceFiles:
    """The files of one load and the problems found in them."""

    def __init__(self, user_path: str, workspace: Workspace, *, allow_external: bool = False) -> None:
        self.user_path = user_path
        self.workspace = workspace
        #: whether a package (.ssp) may reference files outside itself ('../', absolute, file://)
        self.allow_external = allow_external
        self.problems = Problems()
        base = os.path.dirname(user_path)
        self._roots: list[tuple[str, str]] = [(os.path.realpath(base or "."), base)]  # (real folder, display prefix)
        self._docs: dict[str, XmlDoc | None] = {}

    # ---------------------------------------------------------------- naming

    def display(self, real: str) -> str:
        """How a file is named in messages: relative to the user's folder or 'archive.ssp!member'."""
        real = os.path.realpath(real)
        for folder, prefix in self._roots:
            if real == folder or real.startswith(folder + os.sep):
                rel = os.path.relpath(real, folder).replace(os.sep, "/")
                if prefix.endswith("!"):
                    return prefix + rel
                return os.path.join(prefix, rel) if prefix else rel
        return real

    def extract(self, path: str, display: str) -> str:
        """Extract an archive into the workspace (raises ValidationError); returns the folder."""
        dest = extract_archive(path, display, self.workspace)
        self._roots.insert(0, (os.path.realpath(dest), display + "!"))
        return dest

    # ---------------------------------------------------------------- reading

    def read_xml(self, real: str, display: str | None = None, confine: str | None = None,
                 data: bytes | None = None) -> XmlDoc | None:
        """Parse and validate a file once (cached by real path); None when unreadable (reported)."""
        key = os.path.realpath(real) if data is None else f"{real}#{display}"
        if key in self._docs:
            return self._docs[key]
        disp = display or self.display(real)
        root = parse_file(real, disp, self.problems, data=data)
        doc = None
        if root is not None:
            doc = XmlDoc(display=disp, path=os.path.realpath(real), root=root,
                         base_dir=os.path.dirname(os.path.realpath(real)), confine=confine,
                         version=(root.get("version") or "").strip())
            ns, _ = split_tag(root.tag)
            if ns in (SSD_NS, SSV_NS, SSM_NS):
                if not self._version_ok(doc):
                    doc.checked = False
                else:
                    validate(doc, self.problems)
        self._docs[key] = doc
        return doc

    def _version_ok(self, doc: XmlDoc) -> bool:
        v = doc.version
        if v.startswith("1.") or v.startswith("2.") or v in ("1", "2"):
            return True
        self.problems.add(doc.at(doc.root), f"{label(doc.root.tag)}@version",
                          f"'{v}' is not an SSP version this reader knows" if v else "is missing",
                          "write version=\"1.0\" or version=\"2.0\"")
        return False

    def resolve_uri(self, doc: XmlDoc, uri: str | None, el: etree._Element, attr: str,
                    base_dir: str | None = None) -> tuple[str | None, str]:
        """Resolve a (relative) URI attribute to an absolute path; returns (path or None, fragment)."""
        where, elabel = doc.at(el), f"{label(el.tag)}@{attr}"
        if uri is None:
            return None, ""
        if uri.strip() == "":
            self.problems.add(where, elabel, "is empty", "give the path of the file relative to the .ssd file")
            return None, ""
        parts = urlsplit(uri.strip())
        frag = unquote(parts.fragment)
        if parts.scheme == "file":
            if parts.netloc not in ("", "localhost"):
                self.problems.add(where, elabel, f"'{uri}' names another host",
                                  "use a relative path or a local file: URI")
                return None, frag
            path = os.path.normpath(url2pathname(unquote(parts.path)))
        elif parts.scheme:
            self.problems.add(where, elabel, f"the URI scheme '{parts.scheme}:' of '{uri}' is not supported",
                              "put the file into the package (or next to the .ssd) and give a relative path")
            return None, frag
        else:
            rel = unquote(parts.path)
            if not rel:
                return None, frag  # same-document reference ('#id')
            if os.path.isabs(rel):
                path = os.path.normpath(rel)
            else:
                path = os.path.normpath(os.path.join(base_dir or doc.base_dir, rel.replace("/", os.sep)))
        # a package is self-contained: relative ('../'), absolute and file: references alike
        # must stay inside it unless the user allows external files
        if doc.confine is not None and base_dir is None and not self.allow_external:
            root = os.path.realpath(doc.confine)
            real = os.path.realpath(path)
            if real != root and not real.startswith(root + os.sep):
                self.problems.add(where, elabel, f"'{uri}' points outside the package",
                                  "put the file into the .ssp archive and reference it relative to the .ssd, "
                                  "or allow files outside the package with --allow-external")
                return None, frag
        return path, frag

    def read_fmu_member(self, fmu: str | None, fmu_display: str, component: str, doc: XmlDoc,
                        el: etree._Element, attr: str) -> tuple[str, bytes] | None:
        """The file el@attr names inside the FMU of ``component`` (sourceBase="component"):
        (display name, bytes), or None (reported, or the FMU itself is missing and reported)."""
        src_attr = el.get(attr) or ""
        where = doc.at(el)
        rel = unquote(urlsplit(src_attr).path).lstrip("/")
        parts = [p for p in rel.split("/") if p not in ("", ".")]
        if not parts or ".." in parts or urlsplit(src_attr).scheme:
            self.problems.add(where, f"{label(el.tag)}@{attr}", f"'{src_attr}' is not a path inside the FMU",
                              "give a relative path such as resources/parameters.ssv")
            return None
        if not fmu or not os.path.isfile(fmu):
            return None  # missing FMU already reported
        member = "/".join(parts)
        try:
            with zipfile.ZipFile(fmu) as zf:
                info = zf.getinfo(member)
                if info.file_size > MAX_FMU_MEMBER_BYTES:
                    raise ValueError("too large")
                data = zf.read(info)
        except KeyError:
            self.problems.add(where, f"{label(el.tag)}@{attr}", f"the FMU of '{component}' has no file '{member}'",
                              "correct the path (sourceBase=\"component\" resolves inside the FMU)")
            return None
        except (zipfile.BadZipFile, OSError, ValueError) as e:
            self.problems.add(where, f"{label(el.tag)}@{attr}", f"cannot read '{member}' from the FMU of "
                              f"'{component}' ({e})", "check the FMU")
            return None
        return f"{fmu_display}!{member}", data


def fmu_exists(path: str) -> bool:
    """An FMU file, or an unpacked FMU folder with its modelDescription.xml."""
    if os.path.isfile(path):
        return True
    return os.path.isdir(path) and os.path.isfile(os.path.join(path, "modelDescription.xml"))


def is_zip(path: str) -> bool:
    try:
        with open(path, "rb") as f:
            head = f.read(4)
    except OSError:
        return False
    return head in (b"PK\x03\x04", b"PK\x05\x06") or (path.lower().endswith(".ssp") and zipfile.is_zipfile(path))
