"""Safe YAML loading that keeps line and column of every key and value.

Only the safe constructors run (a `!!python/...` tag is an error), duplicate
keys are errors (PyYAML silently keeps the last), YAML 1.1's traps are errors
(`on`/`off`/`yes`/`no` as booleans, `1:30` as base 60, `017` as octal: only
`true`/`false` are booleans; quote the others), and every mapping and
sequence remembers where each of its entries stood, so that a checker can
say `file:line:col: message`. Shared by cell files and task scripts.

Bounded: a file over `MAX_BYTES` is refused unread, and a document whose aliases would
expand it past `MAX_NODES` values (an alias bomb: a few kB that expand to gigabytes) is
refused before anything is built. A value its tag cannot read (`!!float abc`, an integer of
thousands of digits) is an error at its position; a date (YAML 1.1's timestamps) is kept as
the text it is.

By default the first problem raises `CellFileError`. Given an `errors` list,
`load_marked` records the data problems (duplicate key, trap, bad key) there
and goes on: a duplicate keeps the first value, a trap keeps its text as a
string. Syntax errors always raise.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from robline.errors import CellFileError, SourceMark, excerpt

#: the characters YAML 1.1 takes as line breaks besides CR and LF (NEL, LS, PS)
_ODD_BREAKS = re.compile("[\u0085\u2028\u2029]")
#: the largest cell or task file read [bytes] (the shipped ones are 4-15 kB)
MAX_BYTES = 1_000_000
#: the most values (mappings, lists, scalars) a document may expand to, its aliases counted
#: as often as they are used (the shipped cells hold about 1 300)
MAX_NODES = 50_000


class MarkedMap(dict):
    """A dict from YAML that knows the position of itself, each key and each value."""

    mark: SourceMark
    key_marks: dict[Any, SourceMark]
    value_marks: dict[Any, SourceMark]


class MarkedList(list):
    """A list from YAML that knows the position of itself and of each item."""

    mark: SourceMark
    item_marks: list[SourceMark]


#: libyaml's scanner and parser when PyYAML has them (about 10x faster), with the same safe
#: constructors and resolver as the pure-Python SafeLoader
_SafeBase: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(_SafeBase):
    """SafeLoader building MarkedMap / MarkedList and rejecting duplicate keys."""

    filename = "<string>"
    errors: list[tuple[SourceMark, str]] | None = None

    def problem(self, message: str, mark: SourceMark) -> None:
        """Raise, or record when collecting."""
        if self.errors is None:
            raise CellFileError(message, mark)
        self.errors.append((mark, message))

    def _mark(self, node: yaml.Node) -> SourceMark:
        m = node.start_mark
        return SourceMark(self.filename, m.line + 1, m.column + 1)

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """PyYAML's, with a value its tag cannot read an error at its position."""
        try:
            return super().construct_object(node, deep)
        except (CellFileError, yaml.YAMLError):
            raise
        except (ValueError, TypeError, AttributeError, OverflowError) as exc:
            tag = str(node.tag).replace("tag:yaml.org,2002:", "!!")
            what = excerpt(node.value) if isinstance(node, yaml.ScalarNode) else "the value"
            why = "too many digits" if "digits" in str(exc) else "not of that kind"
            raise CellFileError(
                f"{what} cannot be read as {tag} ({why})", self._mark(node)
            ) from None


def _expanded_size(root: yaml.Node, limit: int) -> tuple[int, yaml.Node | None]:
    """How many values `root` expands to, each alias counted as often as it is used (memoised
    per node, so a bomb costs its size in nodes, not its expansion), and the first node whose
    expansion passes `limit` (None if none does)."""
    sizes: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        if id(node) in sizes:
            continue
        children: list[yaml.Node] = []
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        if not done:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in sizes)
            continue
        total = 1 + sum(sizes.get(id(c), 0) for c in children)
        sizes[id(node)] = total
        if total > limit:
            return total, node
    return sizes.get(id(root), 0), None


def _construct_map(loader: _Loader, node: yaml.MappingNode) -> MarkedMap:
    loader.flatten_mapping(node)
    out = MarkedMap()
    out.mark = loader._mark(node)
    out.key_marks, out.value_marks = {}, {}
    for knode, vnode in node.value:
        key = loader.construct_object(knode, deep=True)
        kmark = loader._mark(knode)
        try:
            hash(key)
        except TypeError:
            loader.problem("a mapping key must be a plain name", kmark)
            continue
        if key in out:
            first = out.key_marks[key]
            loader.problem(
                f"duplicate key {key!r} (first given at line {first.line}, column {first.col})",
                kmark,
            )
            loader.construct_object(vnode, deep=True)  # its own problems still count
            continue
        out[key] = loader.construct_object(vnode, deep=True)
        out.key_marks[key] = kmark
        out.value_marks[key] = loader._mark(vnode)
    return out


def _construct_seq(loader: _Loader, node: yaml.SequenceNode) -> MarkedList:
    out = MarkedList(loader.construct_object(child, deep=True) for child in node.value)
    out.mark = loader._mark(node)
    out.item_marks = [loader._mark(child) for child in node.value]
    return out


_TRUE_FALSE = ("true", "false")


def _construct_bool(loader: _Loader, node: yaml.ScalarNode) -> bool | str:
    text = node.value
    if text.lower() not in _TRUE_FALSE:
        loader.problem(
            f"YAML 1.1 reads {text!r} as a boolean: write true or false, or quote it "
            f"('{text}') if you mean the word",
            loader._mark(node),
        )
        return text  # kept as the string (collecting errors)
    return text.lower() == "true"


def _construct_int(loader: _Loader, node: yaml.ScalarNode) -> int | str:
    text = node.value.replace("_", "")
    digits = text.lstrip("+-")
    if ":" in text:
        loader.problem(
            f"YAML 1.1 reads {node.value!r} as a base-60 number "
            f"({yaml.SafeLoader.construct_yaml_int(loader, node)}): "
            "quote it if you mean a time or a ratio",
            loader._mark(node),
        )
        return node.value
    if len(digits) > 1 and digits[0] == "0" and digits[1].isdigit():
        loader.problem(
            f"YAML 1.1 reads {node.value!r} as an octal number "
            f"({yaml.SafeLoader.construct_yaml_int(loader, node)}): write {int(digits)} "
            "without the leading zero, or quote it",
            loader._mark(node),
        )
        return node.value
    return yaml.SafeLoader.construct_yaml_int(loader, node)


def _construct_float(loader: _Loader, node: yaml.ScalarNode) -> float | str:
    if ":" in node.value:
        loader.problem(
            f"YAML 1.1 reads {node.value!r} as a base-60 number: quote it", loader._mark(node)
        )
        return node.value
    return yaml.SafeLoader.construct_yaml_float(loader, node)


def _construct_timestamp(loader: _Loader, node: yaml.ScalarNode) -> str:
    return str(node.value)  # a date is not robline data: its text, for the checks to name


_Loader.add_constructor("tag:yaml.org,2002:timestamp", _construct_timestamp)
_Loader.add_constructor("tag:yaml.org,2002:bool", _construct_bool)
_Loader.add_constructor("tag:yaml.org,2002:float", _construct_float)
_Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)
_Loader.add_constructor("tag:yaml.org,2002:map", _construct_map)
_Loader.add_constructor("tag:yaml.org,2002:seq", _construct_seq)


def load_marked(
    text: str, filename: str = "<string>", errors: list[tuple[SourceMark, str]] | None = None
) -> Any:
    """Parse YAML text into MarkedMap / MarkedList / scalars; errors as `CellFileError`
    (data problems appended to `errors` instead, when it is given)."""
    if len(text) > MAX_BYTES:
        raise CellFileError(
            f"the file is {len(text)} characters long: robline reads cell and task files of "
            f"at most {MAX_BYTES} (is it the right file?)",
            SourceMark(filename, 1, 1),
        )
    odd = _ODD_BREAKS.search(text)
    if odd is not None:  # YAML would break the line there, and every position after it shift
        line, col = _line_col(text, odd.start())
        raise CellFileError(
            f"the character U+{ord(odd.group()):04X} is not allowed: YAML reads it as a line "
            "break, an editor does not (write a plain line break, or remove it)",
            SourceMark(filename, line, col),
        )
    loader = _Loader(text)
    loader.filename = filename
    loader.errors = errors
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        size, node = _expanded_size(root, MAX_NODES)
        if node is not None:
            raise CellFileError(
                f"the document expands to over {MAX_NODES} values through its aliases (*name) "
                f"(here {size}): write the values out, or use fewer aliases",
                loader._mark(node),
            )
        return loader.construct_document(root)
    except CellFileError:
        raise
    except yaml.reader.ReaderError as exc:
        line, col = _line_col(text, exc.position)
        char = exc.character if isinstance(exc.character, str) else chr(int(exc.character))
        raise CellFileError(
            f"the character U+{ord(char):04X} is not allowed in a YAML file (a control character)",
            SourceMark(filename, line, col),
        ) from None
    except yaml.MarkedYAMLError as exc:
        m = exc.problem_mark or exc.context_mark
        mark = SourceMark(filename, m.line + 1, m.column + 1) if m else SourceMark(filename, 1, 1)
        problem = exc.problem or "invalid YAML"
        if exc.problem and "could not determine a constructor" in exc.problem:
            tag = exc.problem.split("tag", 1)[-1].strip(" '")
            tag = tag.replace("tag:yaml.org,2002:", "!!")
            problem = f"unsupported YAML tag {tag} (only plain YAML data is accepted)"
        raise CellFileError(problem, mark) from None
    except yaml.YAMLError as exc:
        raise CellFileError(f"invalid YAML: {exc}", SourceMark(filename, 1, 1)) from None
    finally:
        loader.dispose()


def _line_col(text: str, position: int) -> tuple[int, int]:
    """1-based line and column of character `position` of `text`."""
    before = text[:position]
    return before.count("\n") + 1, position - (before.rfind("\n") + 1) + 1


def locate(doc: Any, dotted: str) -> SourceMark | None:
    """Where the key at `dotted` ("simulation.parts.xy_max") stands in a marked document:
    the deepest key of the path that exists (None if not even the first does)."""
    mark, node = None, doc
    for key in dotted.split("."):
        if not isinstance(node, MarkedMap) or key not in node:
            break
        mark, node = node.key_marks[key], node[key]
    return mark


def read_text(path: str | Path, what: str = "file") -> str:
    """A cell or task file's text, read safely: a regular file (not a device or a pipe,
    which may never end), at most `MAX_BYTES`, UTF-8; `CellFileError` at 1:1 otherwise."""
    path = Path(path)
    at = SourceMark(str(path), 1, 1)
    try:
        if not path.is_file():
            why = "no such file" if not path.exists() else "not a regular file"
            raise CellFileError(f"cannot read the {what}: {why}", at)
        with path.open("rb") as f:
            data = f.read(MAX_BYTES + 1)
        if len(data) > MAX_BYTES:
            raise CellFileError(
                f"the {what} is over {MAX_BYTES} bytes: robline reads cell and task files of at "
                f"most {MAX_BYTES} (is it the right file?)",
                at,
            )
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CellFileError(f"cannot read the {what}: not UTF-8 text ({exc.reason})", at) from None
    except OSError as exc:
        raise CellFileError(f"cannot read the {what}: {exc.strerror or exc}", at) from None


def load_marked_file(path: str | Path) -> Any:
    """Read and parse a YAML file (see `load_marked`, `read_text`)."""
    return load_marked(read_text(path), str(path))
