"""TeimOrbit reader: bytes or text to a :class:`~.model.Document`.

The grammar, line by line (blanks are spaces and tabs; a line is one of):

* blank, or a whole-line comment: first non-blank character ``$`` or ``!``;
* ``[NAME]`` block header, ``(NAME)`` sub-block header, ``{col <unit> col ...}`` table
  header, each optionally followed by a trailing comment;
* a table row: values separated by blanks, each a number or a quoted string; a line
  whose first non-blank character is a digit, sign, ``.`` or a quote is a row;
* ``KEY = value`` with value a number (optionally with the unit suffix ``D``), or a
  string in single or double quotes (no escapes; a ``$`` inside is text), then
  optionally blanks and a trailing comment starting with ``$`` or ``!`` (a quote inside a
  comment is text).

Structure: a block runs to the next block; a sub-block to the next sub-block or block;
attributes after a sub-block header belong to the sub-block. A block or sub-block holds
at most one table; its rows follow the header (comment and blank lines may come between
rows) and it ends at the next attribute or header. Rows with no header start a table
without columns. Blocks may repeat (kept in order; lookups find the first).
"""
from __future__ import annotations

import os
import re
from typing import Optional

from .errors import TeimOrbitError
from .model import Document, trusted_attribute, trusted_layout
from .syntax import (ATTR_RE, BLANKS, BLOCK_RE, NUMROW_RE, ROW_START, SUB_RE, THEAD_RE, SyntaxProblem,
                     diagnose_attribute, diagnose_header, header_comment_fields, parse_row, parse_table_header,
                     to_number)

__all__ = ["parse_bytes", "parse_text", "decode"]

_TRUSTED = {"trusted": True}


def decode(data: bytes) -> tuple[str, str, bool]:
    """(text, encoding, had BOM): UTF-8 when the bytes are valid UTF-8, else Latin-1."""
    bom = data.startswith(b"\xef\xbb\xbf")
    if bom:
        data = data[3:]
    try:
        return data.decode("utf-8"), "utf-8", bom
    except UnicodeDecodeError:
        return data.decode("latin-1"), "latin-1", bom


def parse_bytes(data: bytes, source: str = "<bytes>") -> Document:
    if data.isascii():  # the common case: read line by line from the bytes, never a copy of all the text
        return _parse_lines(*_split_lines(data, source), source, encoding="utf-8", bom=False)
    text, encoding, bom = decode(data)
    return parse_text(text, source, encoding=encoding, bom=bom)


def _split_lines(text, source: str):
    """(lines, newline, final newline) of ``text`` (str, or ASCII bytes): ``lines`` an
    iterator over the lines as str without their line ends (no list of them all: a 64 MB
    file has millions), raising TeimOrbitError at a CR inside a line of a LF or CRLF file."""
    binary = isinstance(text, bytes)
    LF, CR = (b"\n", b"\r") if binary else ("\n", "\r")
    nl_at = text.find(LF)
    if nl_at < 0 and CR in text:
        newline = "\r"
    else:
        newline = "\r\n" if nl_at > 0 and text[nl_at - 1:nl_at] == CR else "\n"
    sep = CR if newline == "\r" else LF
    final_newline = text.endswith(sep) or not text
    end = len(text) - 1 if text.endswith(sep) else len(text)
    check_cr = sep == LF and CR in text

    def lines():  # the pieces of text[:end] between separators, as str.split gives them
        if not text:
            return
        start, lineno = 0, 0
        while True:
            stop = text.find(sep, start, end)
            line = text[start:end if stop < 0 else stop]
            if binary:
                line = line.decode("ascii")
            lineno += 1
            if check_cr:
                if line.endswith("\r"):
                    line = line[:-1]
                if "\r" in line:
                    raise TeimOrbitError(source, lineno, line.index("\r") + 1,
                                         "unexpected carriage return (CR) inside the line")
            yield line
            if stop < 0:
                return
            start = stop + 1
    return lines(), newline, final_newline


def parse_text(text: str, source: str = "<string>", *, encoding: str = "utf-8", bom: bool = False) -> Document:
    """Parse TeimOrbit text. Raises TeimOrbitError('file:line:column: ...')."""
    if text.startswith("\ufeff"):
        text, bom = text[1:], True
    return _parse_lines(*_split_lines(text, source), source, encoding=encoding, bom=bom)


def _parse_lines(lines, newline: str, final_newline: bool, source: str, *, encoding: str, bom: bool) -> Document:
    blocks: list[dict] = []
    pending: list[str] = []
    block: Optional[dict] = None
    scope: Optional[dict] = None
    table: Optional[dict] = None     # the table that is open for rows
    attr_fullmatch = ATTR_RE.fullmatch
    numrow_fullmatch = NUMROW_RE.fullmatch
    lineno = 0

    def fail(col: int, reason: str) -> TeimOrbitError:
        return TeimOrbitError(source, lineno, col + 1, reason)

    try:
        for lineno, line in enumerate(lines, 1):
            s = line.lstrip(BLANKS)
            if not s:
                pending.append(line)
                continue
            c = s[0]
            if c == "$" or c == "!":
                pending.append(line)
                continue
            if c in ROW_START:
                # -- table row ---------------------------------------------------------------
                if scope is None:
                    raise fail(len(line) - len(s), "expected a [BLOCK] header before the first table row")
                if table is None:
                    if scope["table"] is not None:
                        raise fail(len(line) - len(s), f"the table of {_where(block, scope)} has ended (an "
                                   "attribute came after it); a block or sub-block holds one table")
                    table = {"columns": None, "units": None, "rows": [], "comment": None, "leading": pending,
                             "row_comments": {}, "header": None, "row_lines": []}
                    pending = []
                    scope["table"] = table
                    scope["table_index"] = len(scope["attributes"])
                elif pending:
                    table["row_comments"][len(table["rows"])] = pending
                    pending = []
                if numrow_fullmatch(line):
                    row = []
                    for t in line.split():
                        if "." in t or "e" in t or "E" in t:
                            row.append(float(t))
                        else:
                            row.append(to_number(t))
                    if any(v == _INF or v == -_INF for v in row):
                        row, _ = parse_row(line)   # raises with the reason
                else:
                    row, _ = parse_row(line)
                table["rows"].append(row)
                table["row_lines"].append(line)
                continue
            if c == "[":
                m = BLOCK_RE.fullmatch(line)
                if m is None:
                    raise diagnose_header(line, "[", "]", "block header")
                name = m.group(2).strip(BLANKS)
                if not name:
                    raise fail(line.index("[") + 1, "expected a block name inside '[]'")
                block = scope = {"name": name, "attributes": [], "table": None, "table_index": None,
                                 "comment": _comment(m, 4), "leading": pending, "header": line, "sub_blocks": []}
                pending = []
                table = None
                blocks.append(block)
                continue
            if c == "(":
                m = SUB_RE.fullmatch(line)
                if m is None:
                    raise diagnose_header(line, "(", ")", "sub-block header")
                if block is None:
                    raise fail(len(line) - len(s), "expected a [BLOCK] header before the first (SUB_BLOCK)")
                name = m.group(2).strip(BLANKS)
                if not name:
                    raise fail(line.index("(") + 1, "expected a sub-block name inside '()'")
                scope = {"name": name, "attributes": [], "table": None, "table_index": None,
                         "comment": _comment(m, 4), "leading": pending, "header": line}
                pending = []
                table = None
                block["sub_blocks"].append(scope)
                continue
            if c == "{":
                m = THEAD_RE.fullmatch(line)
                if m is None:
                    raise diagnose_header(line, "{", "}", "table header")
                if scope is None:
                    raise fail(len(line) - len(s), "expected a [BLOCK] header before the first {table}")
                if scope["table"] is not None:
                    raise fail(len(line) - len(s), f"{_where(block, scope)} already has a table; a block or "
                               "sub-block holds one table (put another one in a (SUB_BLOCK))")
                columns, units = parse_table_header(m.group(2), m.start(2))
                table = {"columns": columns, "units": units, "rows": [], "comment": _comment(m, 4),
                         "leading": pending, "row_comments": {}, "header": line, "row_lines": []}
                pending = []
                scope["table"] = table
                scope["table_index"] = len(scope["attributes"])
                continue
            # -- KEY = value -----------------------------------------------------------------
            m = attr_fullmatch(line)
            if m is None:
                raise diagnose_attribute(line)
            indent, key, sep, sq, dq, num, suffix, pad, marker, ctext, eol = m.groups()
            if not key:
                raise fail(len(indent), "expected a key name before '='")
            if scope is None:
                raise fail(len(indent), "expected a [BLOCK] header before the first attribute")
            if sq is not None:
                value = sq
                raw = "'" + sq + "'"
            elif dq is not None:
                value = dq
                raw = '"' + dq + '"'
            else:
                value = to_number(num, m.start(6))
                raw = num if suffix is None else num + suffix
            scope["attributes"].append(trusted_attribute(
                key, value, raw, suffix, ctext, pending, trusted_layout(indent, sep, pad, marker or "$", eol or "")))
            pending = []
            table = None
    except SyntaxProblem as p:
        raise fail(p.col, p.reason) from None

    for b in blocks:
        _finish_scope(b)
        for sb in b["sub_blocks"]:
            _finish_scope(sb)
    doc = {"blocks": blocks, "trailer": pending,
           "layout": {"newline": newline, "final_newline": final_newline, "encoding": encoding, "bom": bom}}
    doc["file_type"] = _file_type(blocks, source)
    d = Document.model_validate(doc, context=_TRUSTED)
    object.__setattr__(d, "source", source)
    return d


_INF = float("inf")


def _comment(m: re.Match, group: int) -> Optional[str]:
    return None if m.group(group) is None else m.group(group + 1)


def _where(block: Optional[dict], scope: dict) -> str:
    if block is None or scope is block:
        return f"[{scope['name']}]"
    return f"[{block['name']}]({scope['name']})"


def _finish_scope(sc: dict) -> None:
    t = sc["table"]
    if t is not None:
        if sc["table_index"] == len(sc["attributes"]):
            sc["table_index"] = None
    elif sc["table_index"] is not None:
        sc["table_index"] = None


def _file_type(blocks: list[dict], source: str) -> Optional[str]:
    for b in blocks:
        if b["name"].upper() == "MDI_HEADER":
            for a in b["attributes"]:
                if a.key.upper() == "FILE_TYPE" and isinstance(a.value, str) and a.value.strip():
                    return a.value.strip().lower()
    if blocks:
        lines = list(blocks[0]["leading"])
        if blocks[0]["name"].upper() == "MDI_HEADER":
            for a in blocks[0]["attributes"]:
                lines.extend(a.leading)
        ft = header_comment_fields(lines).get("FILE_TYPE")
        if ft:
            return ft.lower()
    ext = os.path.splitext(source)[1].lower().lstrip(".")
    if ext and ext not in ("json", "txt") and ext.isalnum():
        return ext
    return None
