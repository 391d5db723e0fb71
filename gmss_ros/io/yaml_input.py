"""The one way the package reads a YAML file: a strict safe loader and the checks every input file gets.

Every YAML file the package reads -- ROS 2 parameters files (:mod:`gmss_ros.nodes.launch`,
:func:`gmss_ros.io.models.ros_parameters`), model files (:func:`gmss_ros.io.models.read_model_yaml`),
OP4 DOF maps (:mod:`gmss_ros.io.op4`), campaign files (:mod:`gmss_ros.campaign.schema`) and rosbag2
``metadata.yaml`` (:mod:`gmss_ros.io.bag`) -- goes through :class:`UniqueKeyLoader`:

* **duplicate keys are refused.**  PyYAML's ``safe_load`` keeps the last of two equal keys and drops the
  first without a word (two payloads named alike: one case runs).  Here the second occurrence is an error
  naming the key, where it is (its parent keys) and both line numbers.  A merge key (``<<: *anchor``) is not
  a duplicate: the keys written beside it override the merged ones, as YAML specifies;
* otherwise exactly ``yaml.SafeLoader`` (plain data only, no Python objects).

Errors are one line: :func:`load_yaml` raises :class:`YamlInputError` (a ``ValueError``)
``<source>: <what> at line L, column C`` for invalid YAML and
``<source>: duplicate key 'k' (in a.b) on lines 3 and 7 (...)`` for a duplicate.

The module imports PyYAML at import time and nothing else of the package (the node start-up imports it
lazily, only when it reads a parameters file).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

__all__ = ["UniqueKeyLoader", "DuplicateKeyError", "YamlInputError", "load_yaml", "read_yaml", "require_file",
           "format_version_problem"]


class DuplicateKeyError(yaml.YAMLError):
    """A mapping holds one key twice (``str()`` is the one-line reason, without the file)."""

    def __init__(self, key: Any, path: str, first_line: int, second_line: int) -> None:
        self.key, self.path, self.first_line, self.second_line = key, path, first_line, second_line
        inside = f" (in {path})" if path else ""
        where = (f"twice on line {first_line}" if first_line == second_line
                 else f"on lines {first_line} and {second_line}")
        super().__init__(f"duplicate key {key!r}{inside} {where} (a YAML mapping holds each key once: the second "
                         "would silently replace the first)")


class YamlInputError(ValueError):
    """A YAML file that cannot be read: one line naming the file and the problem."""


def _child(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key written twice in one mapping (:class:`DuplicateKeyError`).

    The check runs on the composed node tree before any object is constructed, so the error names the
    key's path (``payloads``, ``events[2]``) and the two lines.  Keys are compared as constructed values
    (``1`` and ``0x1`` are the same integer key; ``'1'`` and ``1`` are not), as the mapping would hold them.
    """

    def construct_document(self, node: yaml.Node) -> Any:  # type: ignore[override]
        self._check_unique(node, "", set())
        return super().construct_document(node)

    def _check_unique(self, node: yaml.Node, path: str, seen: set) -> None:
        if id(node) in seen:  # an alias of a node already checked (anchors may repeat, even recursively)
            return
        seen.add(id(node))
        if isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self._check_unique(item, f"{path}[{i}]", seen)
        elif isinstance(node, yaml.MappingNode):
            first: dict = {}
            for key_node, value_node in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    self._check_unique(value_node, path, seen)
                    continue
                key = self._key_of(key_node)
                line = key_node.start_mark.line + 1
                try:
                    earlier = first.get(key)
                except TypeError:  # an unhashable (collection) key: SafeConstructor refuses it itself
                    earlier = None
                if earlier is not None:
                    raise DuplicateKeyError(key, path, earlier, line)
                try:
                    first[key] = line
                except TypeError:
                    pass
                self._check_unique(value_node, _child(path, key), seen)

    def _key_of(self, key_node: yaml.Node) -> Any:
        if isinstance(key_node, yaml.ScalarNode):
            return self.construct_object(key_node, deep=True)
        return ("<collection key>", id(key_node))  # never equal to another key: not a duplicate


def _reason(exc: yaml.YAMLError) -> str:
    """One line for a PyYAML error: the problem and where (line and column, 1-based)."""
    if isinstance(exc, DuplicateKeyError):
        return str(exc)
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        what = " ".join(str(exc.problem or exc.context or "invalid YAML").split())
        if exc.context and exc.problem:
            what = f"{' '.join(str(exc.context).split())}: {what}"
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        return f"not valid YAML{where}: {what}"
    return f"not valid YAML: {' '.join(str(exc).split())}"


def load_yaml(text: str, source: str | os.PathLike | None = None) -> Any:
    """Parse YAML text with :class:`UniqueKeyLoader`.

    Parameters
    ----------
    text : str
    source : str or path-like, optional
        Named at the start of the message (without it the message is the bare reason, for callers that
        add their own prefix).

    Raises
    ------
    YamlInputError
        Invalid YAML or a duplicate key, one line.
    """
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise YamlInputError(f"{source}: {_reason(exc)}" if source is not None else _reason(exc)) from None


def require_file(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` as a :class:`~pathlib.Path` if it is an existing regular file (or a link to one).

    Raises
    ------
    ValueError
        ``<path>: <what> not found`` or ``<path>: <what> is a directory, not a file`` (or not a regular file).
    """
    p = Path(path)
    if p.is_file():
        return p
    if p.is_dir():
        raise ValueError(f"{p}: {what} is a directory, not a file")
    if p.exists():
        raise ValueError(f"{p}: {what} is not a regular file")
    raise ValueError(f"{p}: {what} not found")


def read_yaml(path: str | os.PathLike, what: str = "YAML file") -> Any:
    """Read and parse a UTF-8 YAML file (:func:`require_file`, then :func:`load_yaml` naming the file).

    Raises
    ------
    ValueError
        Missing, a directory, unreadable, not UTF-8, invalid YAML or a duplicate key: one line naming ``path``.
    """
    p = require_file(path, what)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise YamlInputError(f"{p}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise YamlInputError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    return load_yaml(text, p)


def format_version_problem(value: Any, known: int) -> str | None:
    """Why a ``format_version`` field is not ``known`` (``None`` when it is): the one wording of every reader.

    A quoted ``'1'`` is a string, not the version 1: said so, rather than "unsupported version '1'
    (this reader knows 1)".
    """
    if isinstance(value, int) and not isinstance(value, bool) and value == known:
        return None
    if value is None:
        return f"missing (write format_version: {known})"
    if isinstance(value, str) and value.strip() == str(known):
        return f"{value!r} is a string; write the number without quotes: format_version: {known}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"expected the integer {known}, got {value!r}"
    if isinstance(value, float) and value == known:
        return f"{value!r} is not an integer; write format_version: {known}"
    return f"unsupported version {value!r}: this reader knows version {known} only"
