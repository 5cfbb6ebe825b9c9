"""Reading a design file: YAML with the line of every key, and ``--set KEY=VALUE`` overrides.

Keys are addressed by *paths*: tuples of mapping keys (str) and list indices (int), e.g.
``("part", "parameters", "wheel_diameter")`` or ``("granular", "particles", 0, "radius")``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from workbench.errors import UserError

KeyPath = tuple[str | int, ...]

MAX_DEPTH = 64  # nesting levels of a design or study file (real ones use fewer than 10)
MAX_ALIAS_NODES = 10_000  # values that aliases (*name) and merges (<<:) may copy in all
MAX_INT_DIGITS = 100  # digits of an integer written in a file (no setting needs more than 20)


class YAMLLimitError(yaml.MarkedYAMLError):
    """A file past one of the reader's limits (nesting, alias expansion, integer size); ``advice`` says what
    to do."""

    def __init__(self, problem: str, mark: yaml.Mark | None, advice: str):
        super().__init__(problem=problem, problem_mark=mark)
        self.advice = advice


@dataclass
class Problem:
    """One thing wrong with a design, at a key path."""

    path: KeyPath
    message: str


@dataclass
class DesignSource:
    """The raw design data and where each key came from (a line of the file or a ``--set``)."""

    data: dict[str, Any]
    lines: dict[KeyPath, int] = field(default_factory=dict)
    overridden: dict[KeyPath, str] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)

    def origin(self, path: KeyPath) -> str:
        """"--set ..." when the key (or a section above it) was overridden, else "line N" of the nearest key."""
        for end in range(len(path), 0, -1):
            if path[:end] in self.overridden:
                return f"--set {self.overridden[path[:end]]}"
        for end in range(len(path), 0, -1):
            if path[:end] in self.lines:
                return f"line {self.lines[path[:end]]}"
        return ""


class LineLoader(yaml.SafeLoader):
    """SafeLoader that records the line of every mapping key and list item, and duplicated keys.

    Mapping keys are kept as the text written (a layer named ``0`` is ``"0"``, not the int 0).
    """

    def __init__(self, stream: str):
        super().__init__(stream)
        self.lines: dict[KeyPath, int] = {}
        self.duplicates: list[Problem] = []
        self._depth = 0
        self._seen: set[int] = set()  # ids of the nodes recorded once: meeting one again is an alias
        self._copied = 0  # nodes copied by aliases and merges

    def load_with_lines(self) -> Any:
        node = self.get_single_node()
        if node is None:
            return None
        self._record(node, (), ())
        return self.construct_document(node)

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        # the composer recurses once per level: bound it before Python's recursion limit is reached
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise YAMLLimitError(f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark,
                                     "a design or study needs only a few levels; check the indentation and "
                                     "the brackets")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def _expand(self, node: yaml.Node, ancestors: tuple[int, ...]) -> tuple[int, ...]:
        """Count ``node`` when an alias or a merge copies it; refuse self-reference and alias bombs."""
        if id(node) in ancestors:
            raise YAMLLimitError("an alias refers to a value that contains it", node.start_mark,
                                 "an anchor (&name) cannot be used (*name) inside its own value")
        if len(ancestors) >= MAX_DEPTH:
            raise YAMLLimitError(f"aliases nest values deeper than {MAX_DEPTH} levels", node.start_mark,
                                 "a design or study needs only a few levels; use fewer nested aliases (*name)")
        if id(node) in self._seen:
            self._copied += 1
            if self._copied > MAX_ALIAS_NODES:
                raise YAMLLimitError(f"aliases (*name) and merges (<<:) copy more than {MAX_ALIAS_NODES} values",
                                     node.start_mark, "write the values out, or use fewer aliases of aliases")
        self._seen.add(id(node))
        return ancestors + (id(node),)

    def _record(self, node: yaml.Node, path: KeyPath, ancestors: tuple[int, ...]) -> None:
        ancestors = self._expand(node, ancestors)
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    continue
                if key_node.value == "<<":  # a merge copies the mapping(s) it names: count them, no lines
                    self._count(value_node, ancestors)
                    continue
                key_path = path + (key_node.value,)
                line = key_node.start_mark.line + 1
                if key_path in self.lines:
                    self.duplicates.append(Problem(key_path, f"is given twice (lines {self.lines[key_path]} "
                                                             f"and {line}); keep one"))
                self.lines[key_path] = line
                self._record(value_node, key_path, ancestors)
        elif isinstance(node, yaml.SequenceNode):
            for index, item in enumerate(node.value):
                self.lines[path + (index,)] = item.start_mark.line + 1
                self._record(item, path + (index,), ancestors)

    def _count(self, node: yaml.Node, ancestors: tuple[int, ...]) -> None:
        """Walk what a merge copies, counting it against the alias budget."""
        self._seen.add(id(node))  # what a merge names is copied even the first time it is met
        ancestors = self._expand(node, ancestors)
        if isinstance(node, yaml.MappingNode):
            for _key_node, value_node in node.value:
                self._count(value_node, ancestors)
        elif isinstance(node, yaml.SequenceNode):
            for item in node.value:
                self._count(item, ancestors)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        digits = sum(character.isalnum() for character in node.value)
        if digits > MAX_INT_DIGITS:
            raise YAMLLimitError(f"a number with {digits} digits", node.start_mark,
                                 f"no setting needs more than {MAX_INT_DIGITS} digits; check the value")
        return super().construct_yaml_int(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        self.flatten_mapping(node)
        mapping: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if isinstance(key_node, yaml.ScalarNode):
                key: Any = key_node.value
            else:
                raise yaml.constructor.ConstructorError(
                    "while reading a mapping", node.start_mark, "keys must be plain names", key_node.start_mark)
            mapping[key] = self.construct_object(value_node, deep=deep)
        return mapping


LineLoader.add_constructor("tag:yaml.org,2002:int", LineLoader.construct_yaml_int)


def read_yaml_source(path: Path, kind: str, needs: str, contents: str) -> DesignSource:
    """The YAML mapping in ``path`` (a ``kind`` file: "design", "study") with key lines; a `UserError` for
    missing, unreadable, malformed, empty or non-mapping files. ``needs`` says what an empty file lacks,
    ``contents`` what the top-level mapping holds."""
    if not path.is_file():
        raise UserError(f"{kind} file not found: {path} (check the path; it is relative to {Path.cwd()})")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"cannot read the {kind} file ({error}); save it as UTF-8 text", file=str(path)) from None
    loader = LineLoader(text)
    try:
        data = loader.load_with_lines()
    except YAMLLimitError as error:
        mark = error.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise UserError(f"cannot read the {kind} file{where}: {error.problem}; {error.advice}",
                        file=str(path)) from None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = error.problem or error.context or "malformed YAML"
        raise UserError(f"invalid YAML{where}: {problem}; check the indentation (spaces, not tabs) and quote "
                        "values that contain ': ' or ' #'", file=str(path)) from None
    except yaml.YAMLError as error:
        raise UserError(f"invalid YAML: {error}", file=str(path)) from None
    finally:
        loader.dispose()
    if data is None:
        raise UserError(f"the {kind} file is empty; it needs {needs}", file=str(path))
    if not isinstance(data, dict):
        raise UserError(f"the top level must be a mapping of {contents}, not a {type(data).__name__}",
                        file=str(path))
    return DesignSource(data=data, lines=loader.lines, problems=list(loader.duplicates))


def read_design_source(path: Path) -> DesignSource:
    """The design YAML in ``path`` with key lines (see `read_yaml_source`)."""
    return read_yaml_source(path, "design", "at least the sections 'part:' and 'granular:' (see "
                            "docs/design-format.md)", "sections (name:, part:, granular:, run:, analysis:, output:)")


def apply_overrides(source: DesignSource, overrides: list[str] | tuple[str, ...]) -> None:
    """Apply ``KEY=VALUE`` overrides in order (VALUE read as YAML); bad ones become problems."""
    for text in overrides:
        key, sep, raw_value = text.partition("=")
        segments = [segment.strip() for segment in key.replace("[", ".").replace("]", "").split(".")]
        if not sep or not all(segments):
            source.problems.append(Problem((), f"--set {text!r}: write KEY=VALUE with a dotted key, "
                                               "e.g. --set run.duration=1s"))
            continue
        try:
            value = _override_value(raw_value)
        except (yaml.YAMLError, ValueError):  # ValueError: an integer past Python's int-text limit
            value = raw_value  # e.g. "a: b" -- let the key's validator judge the plain text
        path = _set(source, segments, value, text)
        if path is not None:
            source.overridden[path] = text


def _override_value(raw_value: str) -> Any:
    """The YAML value of ``--set KEY=VALUE`` (None for an empty VALUE), read with the file reader's limits."""
    if not raw_value.strip():
        return None
    loader = LineLoader(raw_value)
    try:
        return loader.load_with_lines()
    finally:
        loader.dispose()


def _set(source: DesignSource, segments: list[str], value: Any, text: str) -> KeyPath | None:
    node: Any = source.data
    path: KeyPath = ()
    for position, segment in enumerate(segments):
        last = position == len(segments) - 1
        if isinstance(node, dict):
            step: str | int = segment
            if last:
                node[step] = value
            elif node.get(step) is None:
                node[step] = {}  # a missing or empty section: it comes from this override
                source.overridden.setdefault(path + (step,), text)
        elif isinstance(node, list) and segment.isdigit() and int(segment) < len(node):
            step = int(segment)
            if last:
                node[step] = value
        else:
            where = ".".join(str(s) for s in path) or "the design"
            source.problems.append(Problem(path, f"--set {text!r}: {where} has no part {segment!r} to set "
                                                 f"(it is {_kind_of(node)})"))
            return None
        path += (step,)
        node = node[step]
    return path


def _kind_of(node: Any) -> str:
    if isinstance(node, list):
        return f"a list of {len(node)} items; use an index 0..{len(node) - 1}"
    return f"the value {node!r}"
