"""The one reader of the project's YAML and JSON files (issue 19).

Scenarios, parameter files, sweep specs, supervisor and threshold files, the
``-p``/``--change`` values of a launch, weights and specs all come through
:func:`load_yaml` / :func:`load_json` (or their ``*_text`` forms), so every
file is held to the same rules before anything uses it:

* at most :data:`MAX_YAML_BYTES` (YAML) or :data:`MAX_JSON_BYTES` (JSON) on
  disk, checked from the file's size before it is read;
* UTF-8 text;
* no key given twice in one mapping (PyYAML and ``json`` silently keep the
  last one): the refusal names the key and both places, ``file:line``;
* YAML aliases may not make the document bigger than :data:`MAX_YAML_NODES`
  nodes once expanded (an 856-byte "billion laughs" expands to 10^9): the
  size is counted on the composed graph, each shared node once, before any
  Python object is built, so refusing costs as little as parsing the text.

Every refusal is an :class:`InputError` (a ValueError) with one line naming the
file. A text parsed once is not parsed again in the same process: the document
is remembered by its text (up to :data:`REMEMBERED_DOCUMENTS` texts of at most
:data:`REMEMBERED_BYTES` each) and every later call gets a fresh copy of it (a
pickle round trip: a caller may change what it gets). A sweep of short runs
loads the same scenario and weights files every run, and the YAML parser costs
milliseconds per file; the file is still read every time, so an edited file is
parsed anew.
"""
from __future__ import annotations

import json
import pickle
from pathlib import Path

import yaml

# Far above any file the project writes or reads (its biggest YAML is a few kB, its
# biggest JSON, classifier weights, about 50 kB), far below what would take long to parse.
MAX_YAML_BYTES = 4 * 1024 * 1024
MAX_JSON_BYTES = 64 * 1024 * 1024
# Expanded YAML nodes (scalars, sequences, mappings; a node reached through n aliases
# counts n times): a 4 MiB file without aliases has fewer than this.
MAX_YAML_NODES = 2_000_000
# Documents remembered by their text (see the module text): how many, and the largest text.
REMEMBERED_DOCUMENTS = 64
REMEMBERED_BYTES = 1024 * 1024
_documents: dict[tuple[str, str], bytes] = {}    # (kind, text) -> the parsed document, pickled


class InputError(ValueError):
    """A file the project cannot read as it is; the message is one line naming the file."""


def _remembered(kind: str, text: str, parse):
    """``parse()``'s document for ``text``, parsed only the first time (a fresh copy every time).
    Only documents that parsed are remembered: a refused text is refused anew, with its message."""
    key = (kind, text)
    blob = _documents.get(key)
    if blob is None:
        document = parse()
        if len(text) > REMEMBERED_BYTES:
            return document
        blob = pickle.dumps(document, protocol=pickle.HIGHEST_PROTOCOL)
        if len(_documents) >= REMEMBERED_DOCUMENTS:
            _documents.clear()
        _documents[key] = blob
        return document
    return pickle.loads(blob)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def read_text(path, what: str = "file", max_bytes: int = MAX_YAML_BYTES) -> str:
    """The UTF-8 text of ``path``; InputError if missing, unreadable, larger than
    ``max_bytes`` or not UTF-8 (``what`` says what the file is, e.g. "parameter file")."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if path.is_dir():
            raise InputError(f"{what} {path}: cannot be read (a folder, not a file)")
        if size > max_bytes:
            raise InputError(f"{what} {path}: {size} bytes, more than the {max_bytes} bytes this project "
                             "reads from such a file")
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{what} {path}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:   # grew since stat (a fifo, a file being written)
        raise InputError(f"{what} {path}: more than the {max_bytes} bytes this project reads from such a file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None


# -- YAML -------------------------------------------------------------------

def _expanded_size(root, limit: int) -> int:
    """Nodes of the composed document with every alias expanded, stopping past ``limit``
    (a document that contains itself counts as past it). Iterative, and each distinct node
    is sized once, so sizing a bomb costs about as much as reading its text."""
    memo: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if not done and key in memo:
            continue
        if isinstance(node, yaml.ScalarNode):
            memo[key] = 1
            continue
        children = [c for pair in node.value for c in pair] if isinstance(node, yaml.MappingNode) \
            else list(node.value)
        if done:
            open_nodes.discard(key)
            memo[key] = min(1 + sum(memo[id(c)] for c in children), limit + 1)
            continue
        if any(id(c) in open_nodes for c in children) or key in open_nodes:
            return limit + 1   # an alias to an enclosing node: endless once expanded
        open_nodes.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in memo)
    return memo[id(root)]


class _Loader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and documents that aliases blow up."""

    source = "<text>"

    def get_single_node(self):
        node = super().get_single_node()
        if node is not None and _expanded_size(node, MAX_YAML_NODES) > MAX_YAML_NODES:
            raise InputError(f"{self.source}: YAML aliases expand it past {MAX_YAML_NODES} values; "
                             "refused (write the values out, or use fewer aliases)")
        return node

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue   # '<<' merges: the mapping's own keys may override merged ones
                try:
                    key = self.construct_object(key_node, deep=True)
                    hash(key)
                except TypeError:
                    continue   # the constructor below refuses an unhashable key
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise InputError(f"{self.source}:{line}: key {key!r} given twice "
                                     f"(first at {self.source}:{seen[key]}); a repeated key would "
                                     "silently replace the first")
                seen[key] = line
        return super().construct_mapping(node, deep=deep)



def load_yaml_text(text: str, source: str = "<text>"):
    """The YAML document in ``text`` (``source`` names it in messages); InputError if
    it is not YAML, repeats a key, or expands past :data:`MAX_YAML_NODES`."""
    if len(text) > MAX_YAML_BYTES:
        raise InputError(f"{source}: more than the {MAX_YAML_BYTES} bytes this project reads as YAML")
    return _remembered("yaml", text, lambda: _parse_yaml(text, source))


def _parse_yaml(text: str, source: str):
    loader = _Loader(text)
    loader.source = source
    try:
        return loader.get_single_data()
    except InputError:
        raise
    except yaml.YAMLError as exc:
        raise InputError(f"{source}: not valid YAML: {_one_line(exc)}") from None
    except RecursionError:
        raise InputError(f"{source}: nested too deeply to read") from None
    finally:
        loader.dispose()


def load_yaml(path, what: str = "file"):
    """The YAML document in file ``path`` (see :func:`read_text` and :func:`load_yaml_text`)."""
    return load_yaml_text(read_text(path, what, MAX_YAML_BYTES), f"{what} {path}" if what else str(path))


# -- JSON -------------------------------------------------------------------

class _Duplicate(Exception):
    pass


def _refuse_duplicates(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise _Duplicate(key)
        out[key] = value
    return out


def _duplicate_places(text: str):
    """(key, first offset, second offset) of the first key repeated within one JSON object.
    Only called once json has found one, so it may take the slow path."""
    from json.decoder import scanstring

    stack: list = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "{":
            stack.append({})
        elif c == "[":
            stack.append(None)
        elif c in "}]":
            if stack:
                stack.pop()
        elif c == '"':
            value, end = scanstring(text, i + 1)
            j = end
            while j < n and text[j] in " \t\r\n":
                j += 1
            if stack and isinstance(stack[-1], dict) and j < n and text[j] == ":":
                if value in stack[-1]:
                    return value, stack[-1][value], i
                stack[-1][value] = i
            i = end
            continue
        i += 1
    return None


def load_json_text(text: str, source: str = "<text>"):
    """The JSON document in ``text``; InputError if it is not JSON or repeats a key."""
    return _remembered("json", text, lambda: _parse_json(text, source))


def _parse_json(text: str, source: str):
    try:
        return json.loads(text, object_pairs_hook=_refuse_duplicates)
    except _Duplicate as dup:
        found = _duplicate_places(text)
        if found is None:
            raise InputError(f"{source}: key {dup.args[0]!r} given twice in one object") from None
        key, first, second = found
        line = text.count("\n", 0, second) + 1
        raise InputError(f"{source}:{line}: key {key!r} given twice (first at {source}:"
                         f"{text.count(chr(10), 0, first) + 1}); a repeated key would silently "
                         "replace the first") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except RecursionError:
        raise InputError(f"{source}: nested too deeply to read") from None


def load_json(path, what: str = "file"):
    """The JSON document in file ``path`` (see :func:`read_text` and :func:`load_json_text`)."""
    return load_json_text(read_text(path, what, MAX_JSON_BYTES), f"{what} {path}" if what else str(path))
