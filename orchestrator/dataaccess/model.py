"""The document model of a TeimOrbit property file (frozen pydantic models).

A :class:`Document` is a list of :class:`Block` s (``[NAME]``); a block holds
:class:`Attribute` s (``KEY = value``), at most one :class:`Table` (``{col col}`` and rows)
and :class:`SubBlock` s (``(NAME)``), which hold attributes and at most one table.

Content and layout are kept apart:

* content: names, values, comments (trailing ``$ ...`` ones in ``comment``, whole-line
  comments and blank lines in ``leading``, i.e. the lines before the element), table
  columns, unit tags, rows and the order of a table among the attributes;
* layout: the original text of values (``raw``) and header lines, the whitespace around
  keys, ``=`` and comments, the raw text of table rows, line endings, encoding, BOM.

The writer uses the layout where it still matches the content, so a file that is read
and written back unchanged comes out byte for byte; :meth:`Document.normalized` drops the
layout, leaving what the writer needs to write a canonical file with the same content.

Names (blocks, sub-blocks, keys) are matched without regard to case and kept as written.
"""
from __future__ import annotations

import math
from typing import Any, Iterator, Literal, Optional, Union

import dataclasses

from pydantic import (BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr,
                      ValidationInfo, field_validator, model_validator)
from pydantic.dataclasses import dataclass as _pydantic_dataclass

from .syntax import header_comment_fields

__all__ = ["Scalar", "Attribute", "AttributeLayout", "Table", "SubBlock", "Block",
           "DocumentLayout", "Document", "Quantity"]

#: An attribute value or a table cell: an integer, a real or a string.
Scalar = Union[StrictInt, StrictFloat, StrictStr]

_FROZEN = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
# Attributes are by far the most numerous objects of a document (a 64 MB file holds about 2
# million): frozen slotted dataclasses (validated by pydantic all the same) take about a
# tenth of a BaseModel's memory (no instance dict, no fields-set).
_COMPACT = ConfigDict(extra="forbid", allow_inf_nan=False)

# Characters a block, sub-block or key name may not contain (they delimit the syntax).
_NAME_FORBIDDEN = frozenset("[]{}()$!='\"\r\n")
_KEY_BAD_START = frozenset("0123456789+-.")
_BLANKS = " \t"


def _trusted(info: ValidationInfo) -> bool:
    """The parser validates what it builds itself; it passes ``context={'trusted': True}``."""
    ctx = info.context
    return bool(ctx) and ctx.get("trusted", False)


def check_name(name: str, what: str) -> str:
    if not name or name.strip(_BLANKS) != name:
        raise ValueError(f"{what} {name!r} must be non-empty without leading or trailing blanks")
    bad = _NAME_FORBIDDEN.intersection(name)
    if bad:
        raise ValueError(f"{what} {name!r} may not contain {''.join(sorted(bad))!r}")
    return name


def check_leading(lines: list[str]) -> list[str]:
    for line in lines:
        if "\n" in line or "\r" in line:
            raise ValueError(f"comment line {line!r} may not contain a line break")
        s = line.lstrip(_BLANKS)
        if s and s[0] not in "$!":
            raise ValueError(f"line {line!r} is neither blank nor a comment starting with $ or !")
    return lines


def check_comment(comment: Optional[str]) -> Optional[str]:
    if comment is not None:
        if "\n" in comment or "\r" in comment:
            raise ValueError(f"comment {comment!r} may not contain a line break")
        if comment != comment.rstrip(_BLANKS):
            raise ValueError(f"comment {comment!r} may not end with blanks (they are layout)")
    return comment


def check_string_value(value: str) -> str:
    if "\n" in value or "\r" in value:
        raise ValueError(f"string {value!r} may not contain a line break")
    if "'" in value and '"' in value:
        raise ValueError(f"string {value!r} cannot be written: it holds both quote characters")
    return value


def _blank(s: str, what: str) -> str:
    if s.strip(_BLANKS):
        raise ValueError(f"{what} {s!r} may hold only spaces and tabs")
    return s


@_pydantic_dataclass(frozen=True, slots=True, config=_COMPACT)
class AttributeLayout:
    """Whitespace of one ``KEY = value $comment`` line, so it can be written back as it was."""

    indent: str = Field("", description="blanks before the key")
    sep: str = Field(" = ", description="from the end of the key to the value: blanks, '=', blanks")
    pad: str = Field("", description="blanks after the value (before the comment, or to the end of the line)")
    marker: Literal["$", "!"] = Field("$", description="the character that starts the trailing comment")
    eol: str = Field("", description="blanks after the comment")

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> "AttributeLayout":
        if not _trusted(info):
            _blank(self.indent, "indent")
            _blank(self.pad, "pad")
            _blank(self.eol, "eol")
            if self.sep.count("=") != 1 or self.sep.replace("=", "").strip(_BLANKS):
                raise ValueError(f"sep {self.sep!r} must be '=' with optional blanks around it")
        return self


@_pydantic_dataclass(frozen=True, slots=True, config=_COMPACT)
class Attribute:
    """``KEY = value`` with an optional trailing comment.

    ``value`` is an int (``500``), a float (``4.0652e+005``) or a string (``'mm'``).
    ``raw`` is the value's text in the file (quotes and unit suffix included); the writer
    uses it while it still reads back as ``value``. ``unit_suffix`` is a unit letter
    glued to a number: ``2D`` is 2 degrees (Adams notation), ``value`` then is ``2``.
    ``leading`` is read-only like every other field (the reader shares one empty list).
    """

    key: str
    value: Scalar
    raw: Optional[str] = Field(None, description="the value's text as read; used on write while it still matches value")
    unit_suffix: Optional[Literal["D", "d"]] = Field(None, description="'D' after a number: the number is in degrees")
    comment: Optional[str] = Field(None, description="text after the trailing $ or ! (None: no trailing comment)")
    leading: list[str] = Field(default_factory=list, description="comment and blank lines before this line")
    layout: Optional[AttributeLayout] = None

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> "Attribute":
        if not _trusted(info):
            check_name(self.key, "key")
            if self.key[0] in _KEY_BAD_START:
                raise ValueError(f"key {self.key!r} may not start with a digit, sign or '.'")
            if isinstance(self.value, str):
                check_string_value(self.value)
                if self.unit_suffix is not None:
                    raise ValueError(f"key {self.key!r}: a unit suffix needs a number, not a string")
            elif isinstance(self.value, float) and not math.isfinite(self.value):
                raise ValueError(f"key {self.key!r}: value must be finite")
            check_comment(self.comment)
            check_leading(self.leading)
            if self.raw is not None and ("\n" in self.raw or "\r" in self.raw):
                raise ValueError(f"key {self.key!r}: raw text may not contain a line break")
        return self

    @property
    def is_number(self) -> bool:
        return not isinstance(self.value, str)


class _Scope(BaseModel):
    """What blocks and sub-blocks have in common: attributes and at most one table."""

    model_config = _FROZEN

    name: str
    attributes: list[Attribute] = Field(default_factory=list)
    table: Optional["Table"] = None
    table_index: Optional[int] = Field(
        None, description="number of attributes written before the table; None: the table comes after all of them")
    comment: Optional[str] = Field(None, description="trailing comment on the header line")
    leading: list[str] = Field(default_factory=list, description="comment and blank lines before the header")
    header: Optional[str] = Field(None, description="the header line as read (layout)")

    @model_validator(mode="before")
    @classmethod
    def _table_last(cls, data: Any) -> Any:
        # a table after all attributes is the default: say so with None, as the reader does
        if isinstance(data, dict) and data.get("table_index") is not None:
            attrs = data.get("attributes") or []
            if isinstance(attrs, list) and data["table_index"] == len(attrs) and data.get("table") is not None:
                data = {**data, "table_index": None}
        return data

    def _check_scope(self, what: str) -> None:
        check_name(self.name, what)
        check_comment(self.comment)
        check_leading(self.leading)
        if self.table_index is not None:
            if self.table is None:
                raise ValueError(f"{what} {self.name!r}: table_index without a table")
            if not 0 <= self.table_index <= len(self.attributes):
                raise ValueError(f"{what} {self.name!r}: table_index {self.table_index} out of range")
        if self.header is not None and ("\n" in self.header or "\r" in self.header):
            raise ValueError(f"{what} {self.name!r}: header may not contain a line break")

    # -- lookups (case-insensitive) ------------------------------------------------------
    def attribute(self, key: str) -> Optional[Attribute]:
        """The first attribute called ``key`` (any case), or None."""
        k = key.upper()
        for a in self.attributes:
            if a.key.upper() == k:
                return a
        return None

    def get(self, key: str, default: Any = None) -> Any:
        a = self.attribute(key)
        return default if a is None else a.value

    def __getitem__(self, key: str) -> Scalar:
        a = self.attribute(key)
        if a is None:
            raise KeyError(f"no key {key!r} in {self.name!r}")
        return a.value

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and self.attribute(key) is not None

    def keys(self) -> list[str]:
        return [a.key for a in self.attributes]


class SubBlock(_Scope):
    """``(NAME)`` inside a block: attributes and at most one table, up to the next header."""

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> "SubBlock":
        if not _trusted(info):
            self._check_scope("sub-block")
        return self


class Block(_Scope):
    """``[NAME]``: attributes, at most one table, then sub-blocks, up to the next block."""

    sub_blocks: list[SubBlock] = Field(default_factory=list)

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> "Block":
        if not _trusted(info):
            self._check_scope("block")
        return self

    def sub_block(self, name: str) -> Optional[SubBlock]:
        """The first sub-block called ``name`` (any case), or None."""
        n = name.upper()
        for s in self.sub_blocks:
            if s.name.upper() == n:
                return s
        return None


class Table(BaseModel):
    """``{col <unit> col ...}`` header (optional) and rows of numbers or strings.

    ``columns`` is None for a table without a header line; ``units`` lists the unit tag
    (``<mm>``) of each column, or is None when no column has one.
    """

    model_config = _FROZEN

    columns: Optional[list[str]] = None
    units: Optional[list[Optional[str]]] = None
    rows: list[list[Scalar]] = Field(default_factory=list)
    comment: Optional[str] = Field(None, description="trailing comment on the header line")
    leading: list[str] = Field(default_factory=list, description="comment and blank lines before the header (or first row)")
    row_comments: dict[int, list[str]] = Field(
        default_factory=dict, description="comment and blank lines before row i (for i > 0, or 0 after a header)")
    header: Optional[str] = Field(None, description="the header line as read (layout)")
    row_lines: Optional[list[str]] = Field(None, description="each row's line as read (layout)")

    @field_validator("units", mode="after")
    @classmethod
    def _no_empty_units(cls, v: Optional[list[Optional[str]]]) -> Optional[list[Optional[str]]]:
        if v is not None and all(u is None for u in v):
            return None
        return v

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> "Table":
        if _trusted(info):
            return self
        check_comment(self.comment)
        check_leading(self.leading)
        if self.columns is None:
            if self.units is not None:
                raise ValueError("unit tags need a header (columns)")
            if self.comment is not None:
                raise ValueError("a header comment needs a header (columns)")
            if not self.rows:
                raise ValueError("a table without a header needs at least one row")
            if 0 in self.row_comments:
                raise ValueError("a table without a header keeps the lines before its first row in 'leading'")
        else:
            for c in self.columns:
                if not c or any(ch in c for ch in " \t<>{}\r\n"):
                    raise ValueError(f"column name {c!r} must be non-empty without blanks, '<', '>', braces")
            if self.units is not None:
                if len(self.units) != len(self.columns):
                    raise ValueError("units must have one entry (or None) per column")
                for u in self.units:
                    if u is not None and (not u or u.strip(_BLANKS) != u or any(ch in u for ch in "<>{}\r\n")):
                        raise ValueError(f"unit tag {u!r} must be non-empty without '<', '>', braces or outer blanks")
        for i, row in enumerate(self.rows):
            if not row:
                raise ValueError(f"row {i} is empty")
            for v in row:
                if isinstance(v, str):
                    check_string_value(v)
        for i, lines in self.row_comments.items():
            if not 0 <= i < len(self.rows):
                raise ValueError(f"row_comments key {i} is not a row index")
            check_leading(lines)
        if self.row_lines is not None and len(self.row_lines) != len(self.rows):
            raise ValueError("row_lines must have one line per row")
        return self

    def column(self, name: str) -> list[Scalar]:
        """The values of the column called ``name`` (any case)."""
        if self.columns is None:
            raise KeyError(f"table has no header; no column {name!r}")
        n = name.upper()
        for i, c in enumerate(self.columns):
            if c.upper() == n:
                return [r[i] for r in self.rows if i < len(r)]
        raise KeyError(f"no column {name!r} in table {{{' '.join(self.columns)}}}")

    def unit_of(self, index: int) -> Optional[str]:
        return None if self.units is None else self.units[index]


_Scope.model_rebuild()
SubBlock.model_rebuild()
Block.model_rebuild()


class DocumentLayout(BaseModel):
    """How the file's text was laid out, beyond the lines themselves."""

    model_config = _FROZEN

    newline: Literal["\n", "\r\n", "\r"] = "\n"
    final_newline: bool = True
    encoding: Literal["utf-8", "latin-1"] = "utf-8"
    bom: bool = False


class Quantity(BaseModel):
    """An attribute's value and its SI equivalent (see :meth:`Document.quantity`)."""

    model_config = _FROZEN

    path: str
    value: Scalar
    raw: Optional[str] = None
    dimension: Optional[str] = Field(None, description="e.g. 'force/length'; None: unknown key, no conversion")
    file_unit: Optional[str] = Field(None, description="the unit the file uses for it, e.g. 'newton/mm'")
    si_value: Scalar
    si_unit: Optional[str] = Field(None, description="e.g. 'N/m'; '1' dimensionless; None: not converted")
    note: Optional[str] = None


class Document(BaseModel):
    """A TeimOrbit property file: its blocks and what is needed to write it back."""

    model_config = _FROZEN

    blocks: list[Block] = Field(default_factory=list)
    source: Optional[str] = Field(None, exclude=True, description="the file it was read from (not written to JSON)")
    file_type: Optional[str] = Field(
        None, description="'tir', 'spr', 'dpr', ...: [MDI_HEADER] FILE_TYPE, a header comment, or the file extension")
    trailer: list[str] = Field(default_factory=list, description="comment and blank lines after the last element")
    layout: Optional[DocumentLayout] = None

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> "Document":
        if not _trusted(info):
            check_leading(self.trailer)
        return self

    def __eq__(self, other: object) -> bool:
        # ``source`` says where the document came from; it is not part of its content.
        if not isinstance(other, Document):
            return NotImplemented
        return (self.blocks == other.blocks and self.file_type == other.file_type
                and self.trailer == other.trailer and self.layout == other.layout)

    __hash__ = None  # type: ignore[assignment]

    # -- lookups ---------------------------------------------------------------------------
    def block(self, name: str) -> Optional[Block]:
        """The first block called ``name`` (any case), or None. Repeated blocks: see blocks_named."""
        n = name.upper()
        for b in self.blocks:
            if b.name.upper() == n:
                return b
        return None

    def blocks_named(self, name: str) -> list[Block]:
        n = name.upper()
        return [b for b in self.blocks if b.name.upper() == n]

    def resolve(self, *path: str) -> tuple[Block, Optional[SubBlock], Optional[Attribute]]:
        """Find ``BLOCK``, ``BLOCK.KEY``, ``BLOCK.SUB`` or ``BLOCK.SUB.KEY`` (any case).

        The path may be given as one dotted string or as separate parts. Raises KeyError.
        """
        parts = _split(path)
        b = self.block(parts[0])
        if b is None:
            raise KeyError(f"no block [{parts[0]}]")
        if len(parts) == 1:
            return b, None, None
        if len(parts) == 2:
            a = b.attribute(parts[1])
            if a is not None:
                return b, None, a
            s = b.sub_block(parts[1])
            if s is not None:
                return b, s, None
            raise KeyError(f"no key or sub-block {parts[1]!r} in [{b.name}]")
        if len(parts) == 3:
            s = b.sub_block(parts[1])
            if s is None:
                raise KeyError(f"no sub-block ({parts[1]}) in [{b.name}]")
            a = s.attribute(parts[2])
            if a is None:
                raise KeyError(f"no key {parts[2]!r} in [{b.name}]({s.name})")
            return b, s, a
        raise KeyError(f"path {'.'.join(parts)!r} has more than three parts")

    def attribute(self, *path: str) -> Optional[Attribute]:
        try:
            return self.resolve(*path)[2]
        except KeyError:
            return None

    def get(self, *path: str, default: Any = None) -> Any:
        """``doc.get("MODEL", "FNOMIN")`` or ``doc.get("MODEL.FNOMIN")``: the value, or default."""
        a = self.attribute(*path)
        return default if a is None else a.value

    def __getitem__(self, path: str) -> Any:
        """``doc["VERTICAL.FNOMIN"]`` is a value; ``doc["VERTICAL"]`` a Block; ``doc["A.SUB"]`` a SubBlock."""
        b, s, a = self.resolve(path)
        if a is not None:
            return a.value
        return s if s is not None else b

    def __contains__(self, path: object) -> bool:
        if not isinstance(path, str):
            return False
        try:
            self.resolve(path)
        except KeyError:
            return False
        return True

    def iter_attributes(self) -> Iterator[tuple[Block, Optional[SubBlock], Attribute]]:
        for b in self.blocks:
            for a in b.attributes:
                yield b, None, a
            for s in b.sub_blocks:
                for a in s.attributes:
                    yield b, s, a

    def iter_tables(self) -> Iterator[tuple[Block, Optional[SubBlock], Table]]:
        for b in self.blocks:
            if b.table is not None:
                yield b, None, b.table
            for s in b.sub_blocks:
                if s.table is not None:
                    yield b, s, s.table

    def header(self) -> dict[str, Scalar]:
        """FILE_TYPE, FILE_VERSION, FILE_FORMAT (...) from [MDI_HEADER] or from header comments."""
        b = self.block("MDI_HEADER")
        if b is not None:
            return {a.key.upper(): a.value for a in b.attributes}
        return dict(header_comment_fields(self.blocks[0].leading if self.blocks else self.trailer))

    # -- units -----------------------------------------------------------------------------
    def units(self):
        """The file's unit system from [UNITS] (SI where it says nothing); see units.UnitSystem."""
        from .units import UnitSystem
        return UnitSystem.of(self)

    def quantity(self, *path: str) -> Quantity:
        """An attribute with its dimension, file unit and SI value. Raises KeyError, UnitError."""
        from .units import quantity
        b, s, a = self.resolve(*path)
        if a is None:
            raise KeyError(f"{'.'.join(_split(path))!r} is not an attribute")
        return quantity(self, b, s, a)

    def si(self, *path: str) -> tuple[Scalar, Optional[str]]:
        """``(value in SI, SI unit)``; the unit is None (value unchanged) for unknown keys and strings."""
        q = self.quantity(*path)
        return q.si_value, q.si_unit

    def table_si(self, *path: str) -> tuple[list[Optional[str]], list[list[Scalar]]]:
        """The SI units of a table's columns and its rows converted to SI (unknown: unchanged)."""
        from .units import table_si
        b, s, a = self.resolve(*path)
        scope = s if s is not None else b
        if a is not None or scope.table is None:
            raise KeyError(f"no table in {'.'.join(_split(path))!r}")
        return table_si(self, b, s, scope.table)

    # -- editing (returns new documents) ---------------------------------------------------
    def set(self, *path_and_value: Any) -> "Document":
        """``doc.set("VERTICAL", "FNOMIN", 5000)``: a copy with that value; its layout stays."""
        *path, value = path_and_value
        b, s, a = self.resolve(*path)
        if a is None:
            raise KeyError(f"{'.'.join(_split(tuple(path)))!r} is not an attribute")
        new_a = dataclasses.replace(a, value=value, unit_suffix=a.unit_suffix if not isinstance(value, str) else None)
        scope = s if s is not None else b
        new_scope = scope.model_copy(update={"attributes": [new_a if x is a else x for x in scope.attributes]})
        if s is not None:
            new_b = b.model_copy(update={"sub_blocks": [new_scope if x is s else x for x in b.sub_blocks]})
        else:
            new_b = new_scope
        return self.model_copy(update={"blocks": [new_b if x is b else x for x in self.blocks]})

    def normalized(self) -> "Document":
        """The content without layout: what a canonical write and read of it gives back."""
        def norm_table(t: Optional[Table]) -> Optional[Table]:
            if t is None:
                return None
            return t.model_copy(update={"header": None, "row_lines": None})

        def norm_attr(a: Attribute) -> Attribute:
            return dataclasses.replace(a, raw=None, layout=None)

        blocks = []
        for b in self.blocks:
            subs = [s.model_copy(update={"header": None, "table": norm_table(s.table),
                                         "attributes": [norm_attr(a) for a in s.attributes]})
                    for s in b.sub_blocks]
            blocks.append(b.model_copy(update={"header": None, "table": norm_table(b.table), "sub_blocks": subs,
                                               "attributes": [norm_attr(a) for a in b.attributes]}))
        return self.model_copy(update={"blocks": blocks, "layout": None})


def _split(path: tuple) -> list[str]:
    if len(path) == 1 and isinstance(path[0], str):
        parts = path[0].split(".")
    else:
        parts = [str(p) for p in path]
    if not parts or any(not p for p in parts):
        raise KeyError(f"bad path {'.'.join(map(str, path))!r}")
    return parts


# ---- trusted construction (the reader's, of what it has just checked) -------------------------------------------
_NO_LINES: list[str] = []  # shared by every attribute without leading lines: never mutated
_layouts: dict[tuple, AttributeLayout] = {}


def trusted_layout(indent: str, sep: str, pad: str, marker: str, eol: str) -> AttributeLayout:
    """One shared AttributeLayout per distinct whitespace (most lines of a file look alike)."""
    key = (indent, sep, pad, marker, eol)
    lay = _layouts.get(key)
    if lay is None:
        if len(_layouts) > 4096:
            _layouts.clear()
        lay = _layouts[key] = _build(AttributeLayout, indent=indent, sep=sep, pad=pad, marker=marker, eol=eol)
    return lay


def trusted_attribute(key: str, value: Scalar, raw: Optional[str], unit_suffix: Optional[str],
                      comment: Optional[str], leading: list[str], layout: AttributeLayout) -> Attribute:
    """An Attribute built without re-running the checks the reader's grammar already made."""
    return _build(Attribute, key=key, value=value, raw=raw, unit_suffix=unit_suffix, comment=comment,
                  leading=leading or _NO_LINES, layout=layout)


def _build(cls, **fields):
    obj = object.__new__(cls)
    for name, value in fields.items():
        object.__setattr__(obj, name, value)
    return obj
