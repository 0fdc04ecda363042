"""Load a YAML problem file into plain data, remembering where every node was written.

YAML is read with PyYAML's safe composer and converted by hand, so that:
- scalars follow the YAML 1.2 core schema (``1e-10`` and ``5e4`` are floats, ``on`` is a string);
- a key given twice in one mapping is an error;
- any tag other than the core ones is refused (nothing is ever constructed from a tag).
"""

from __future__ import annotations

import math
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import ProblemError
from impactc.frontend import limits

JsonPath = tuple[str | int, ...]

_CORE = "tag:yaml.org,2002:"
_FLOAT = re.compile(
    r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$"
    r"|^[-+]?\.(inf|Inf|INF)$|^\.(nan|NaN|NAN)$"
)
_INT = re.compile(r"^[-+]?[0-9]+$|^0o[0-7]+$|^0x[0-9a-fA-F]+$")


class _CoreLoader(yaml.SafeLoader):
    """The safe loader with the YAML 1.2 core schema's implicit types."""


_CoreLoader.yaml_implicit_resolvers = {}
for _tag, _regex, _first in [
    ("null", re.compile(r"^(~|null|Null|NULL|)$"), list("~nN") + [""]),
    ("bool", re.compile(r"^(true|True|TRUE|false|False|FALSE)$"), list("tTfF")),
    ("int", _INT, list("-+0123456789")),
    ("float", _FLOAT, list("-+.0123456789")),
]:
    _CoreLoader.add_implicit_resolver(_CORE + _tag, _regex, _first)


@dataclass(frozen=True)
class NodeInfo:
    position: Position
    key_position: Position | None = None
    # Where the characters of a single-line string start, for positions inside expressions.
    text_start: Position | None = None


@dataclass
class Source:
    """A loaded problem file: its plain data and where each node was written."""

    file: str
    data: Any
    nodes: dict[JsonPath, NodeInfo] = field(default_factory=dict)

    @property
    def directory(self) -> Path:
        return Path(self.file).parent

    def _nearest(self, path: JsonPath) -> NodeInfo:
        path = tuple(path)
        while path not in self.nodes and path:
            path = path[:-1]
        return self.nodes.get(path, NodeInfo(Position(self.file, 1, 1)))

    def pos(self, path: JsonPath) -> Position:
        """Where the value at ``path`` starts (or its nearest written ancestor)."""
        return self._nearest(path).position

    def key_pos(self, path: JsonPath) -> Position:
        """Where the key of the mapping entry at ``path`` is written."""
        info = self._nearest(path)
        return info.key_position or info.position

    def char_pos(self, path: JsonPath, offset: int) -> Position:
        """The file position of character ``offset`` of the string at ``path``."""
        info = self.nodes.get(tuple(path))
        if info is None:
            return self.pos(path)
        if info.text_start is None:
            return info.position
        return info.text_start.shifted(offset)


def load_source(path: str | Path, display_name: str | None = None) -> Source:
    """Read and convert a YAML file; raise ProblemError with positions on any failure."""
    name = display_name or str(path)
    return load_text(_read(Path(path), name), name)


def _read(path: Path, name: str) -> str:
    """The file's text: a regular file under the size limit (a FIFO or /dev/zero would hang
    or fill the memory); an error names the file, never quotes it."""
    limit = limits.MAX_FILE_BYTES if not limits.lifted() else None
    try:
        return read_bounded(path, limit)
    except ValueError as err:
        raise ProblemError([Diagnostic(Position(name, 1, 1), str(err))]) from None


def read_bounded(path: Path, limit: int | None) -> str:
    """A regular file's UTF-8 text, read no further than limit bytes (a file of /proc says it
    is empty and is not; a FIFO blocks; /dev/zero never ends). ValueError says what it is
    not, never what it holds."""
    try:
        info = path.stat()
    except OSError as err:
        raise ValueError(f"cannot read file: {err.strerror or err}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ValueError("not a regular file (impactc reads problem, model and guess files "
                         "only)")
    if limit is not None and info.st_size > limit:
        raise ValueError(f"the file is {info.st_size:,d} bytes; the most impactc reads is "
                         f"{limit:,d} ({limits.LIFT})")
    try:
        with path.open("rb") as handle:
            data = handle.read(limit + 1 if limit is not None else -1)
    except OSError as err:
        raise ValueError(f"cannot read file: {err.strerror or err}") from None
    if limit is not None and len(data) > limit:
        raise ValueError(f"the file is more than {limit:,d} bytes, the most impactc reads "
                         f"({limits.LIFT})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("the file is not UTF-8 text") from None


def _refuse_aliases(text: str, name: str) -> None:
    """YAML anchors and aliases are refused: a few lines of them expand to gigabytes."""
    errors = []
    try:
        for event in yaml.parse(text, Loader=_CoreLoader):
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
                mark = event.start_mark
                errors.append(Diagnostic(Position(name, mark.line + 1, mark.column + 1),
                                         "YAML anchors and aliases ('&name', '*name') are not "
                                         "supported: write the value out"))
                if len(errors) >= 10:
                    break
    except yaml.YAMLError:
        return  # compose reports it, with its position
    if errors:
        raise ProblemError(errors)


def load_text(text: str, name: str) -> Source:
    _refuse_aliases(text, name)
    try:
        root = yaml.compose(text, Loader=_CoreLoader)
    except RecursionError:  # the composer recurses per level: 500 brackets deep is enough
        raise ProblemError([Diagnostic(Position(name, 1, 1), "the YAML nests too deeply "
                                       "(more levels than any problem file needs)")]) from None
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        message = f"invalid YAML: {err.problem or err.context}"
        raise ProblemError([Diagnostic(Position(name, line, col), message)]) from None
    except yaml.YAMLError as err:
        raise ProblemError([Diagnostic(Position(name, 1, 1), f"invalid YAML: {err}")]) from None
    source = Source(name, None)
    errors: list[Diagnostic] = []
    source.data = {} if root is None else _convert(root, (), source, errors, None)
    if errors:
        raise ProblemError(errors)
    return source


def _position(source: Source, mark: yaml.Mark) -> Position:
    return Position(source.file, mark.line + 1, mark.column + 1)


def _convert(node: yaml.Node, path: JsonPath, source: Source, errors: list[Diagnostic],
             key_position: Position | None) -> Any:
    position = _position(source, node.start_mark)
    text_start = None
    if isinstance(node, yaml.ScalarNode) and node.start_mark.line == node.end_mark.line:
        text_start = position.shifted(1 if node.style in ("'", '"') else 0)
    source.nodes[path] = NodeInfo(position, key_position, text_start)
    if isinstance(node, yaml.MappingNode):
        return _convert_mapping(node, path, source, errors)
    if isinstance(node, yaml.SequenceNode):
        _check_tag(node, _CORE + "seq", position, errors)
        return [_convert(item, path + (i,), source, errors, None)
                for i, item in enumerate(node.value)]
    return _convert_scalar(node, position, errors)


def _convert_mapping(node: yaml.MappingNode, path: JsonPath, source: Source,
                     errors: list[Diagnostic]) -> dict[str, Any]:
    _check_tag(node, _CORE + "map", _position(source, node.start_mark), errors)
    result: dict[str, Any] = {}
    first_seen: dict[str, Position] = {}
    for key_node, value_node in node.value:
        key_position = _position(source, key_node.start_mark)
        if not isinstance(key_node, yaml.ScalarNode):
            errors.append(Diagnostic(key_position, "a mapping key must be a plain name"))
            continue
        key = str(key_node.value)
        if key == "<<":
            errors.append(Diagnostic(key_position, "YAML merge keys ('<<') are not supported"))
            continue
        if key in first_seen:
            first = first_seen[key]
            errors.append(Diagnostic(
                key_position, f"key '{key}' is given twice in this mapping "
                f"(first at line {first.line}, column {first.col})"))
            continue
        first_seen[key] = key_position
        result[key] = _convert(value_node, path + (key,), source, errors, key_position)
    return result


def _check_tag(node: yaml.Node, expected: str, position: Position,
               errors: list[Diagnostic]) -> None:
    if node.tag != expected:
        shown = node.tag.replace(_CORE, "!!")
        errors.append(Diagnostic(
            position, f"the YAML tag '{shown}' is not allowed here: a problem file holds plain "
            "data (numbers, strings, lists and mappings)"))


def _convert_scalar(node: yaml.ScalarNode, position: Position, errors: list[Diagnostic]) -> Any:
    tag, value = node.tag, node.value
    if tag == _CORE + "str":
        return value
    if tag == _CORE + "null":
        return None
    if tag == _CORE + "bool":
        return value.lower() == "true"
    if tag == _CORE + "int" and _INT.match(value):
        return int(value, 0) if value[:2] in ("0o", "0x") else int(value)
    if tag == _CORE + "float" and (_FLOAT.match(value) or _INT.match(value)):
        lowered = value.lower()
        if lowered.endswith(".inf"):
            return -math.inf if lowered.startswith("-") else math.inf
        if lowered.endswith(".nan"):
            return math.nan
        return float(value)
    _check_tag(node, _CORE + "str", position, errors)
    return None


@dataclass(frozen=True)
class ModelSource:
    """Where the model's data was written: its own file, or a part of the problem file."""

    source: Source
    prefix: JsonPath

    def pos(self, *path: str | int):
        return self.source.pos(self.prefix + path)

    def key_pos(self, *path: str | int):
        return self.source.key_pos(self.prefix + path)

    def char_pos(self, path: JsonPath, offset: int):
        return self.source.char_pos(self.prefix + path, offset)

    @property
    def directory(self) -> Path:
        return self.source.directory
