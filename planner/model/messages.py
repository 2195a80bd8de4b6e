"""pydantic's errors in the service's words (``field.path: rule``, JSON's types, never Python's
nor the schema's classes) and the base that refuses a JSON boolean where a number is expected.
The schema (:mod:`planner.model.schema`) builds on this module and re-exports its names."""

from __future__ import annotations

import difflib
import json
import re
from typing import Any, get_args

from pydantic import BaseModel, ValidationError, model_validator

#: a discriminated union's tags by the field that holds it (the schema registers ``object``'s
#: shapes): a tag in an error's path is not a key the user wrote
DISCRIMINATED: dict[str, tuple[str, ...]] = {}


class KnownFields(BaseModel):
    """A base for models that forbid unknown keys: an unknown key close to one of the model's
    fields that the input left out (``phalanx`` for ``phalanges``, ``radis`` for ``radius``) gets
    its value swapped for a :class:`Misspelt`, which pydantic still refuses as an extra input,
    and :func:`validation_problems` adds "did you mean 'phalanges'?" to the error."""

    @model_validator(mode="before")
    @classmethod
    def _misspelt(cls, data: Any) -> Any:
        if not isinstance(data, dict) or cls.model_config.get("extra") != "forbid":
            return data
        known = set(cls.model_fields) | {f.alias for f in cls.model_fields.values() if f.alias}
        absent = [name for name in known if name not in data]
        out = data
        for key in data:
            if isinstance(key, str) and key not in known:
                close = difflib.get_close_matches(key, absent, n=1, cutoff=0.7)
                if close:
                    out = {**out, key: Misspelt(data[key], close[0])}
        return out


class Misspelt:
    """The value of an unknown key that looks like a misspelt field (:class:`KnownFields`)."""

    def __init__(self, value: Any, meant: str) -> None:
        self.value = value
        self.meant = meant


class JsonNumbers(KnownFields):
    """A base for input models: a JSON ``true`` or ``false`` is not a number, and a number or a
    string is not a boolean. pydantic's lax mode reads ``true`` as 1 where a number is expected
    (``"radius": true`` was a radius of 1) and ``0`` or ``"yes"`` as a boolean, which the models'
    JSON Schema does not allow (strict mode would also refuse a JSON array where a tuple is
    expected). Such a value, in a field that takes only numbers (also inside its lists) or only
    a boolean, is swapped for a :class:`Mistyped` that no type accepts, so the error names the
    field (a nested model's object is checked by that model)."""

    @model_validator(mode="before")
    @classmethod
    def _json_types(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        out = data
        numbers, booleans = _typed_fields(cls)
        for name in numbers:
            value = data.get(name)
            if value is not None and _holds_bool(value):
                out = {**out, name: _unbooled(value)}
        for name in booleans:
            value = data.get(name)
            if value is not None and value is not True and value is not False:
                out = {**out, name: Mistyped(value, "a boolean")}
        return out


class Mistyped:
    """A JSON value of the wrong type (:class:`JsonNumbers`): pydantic refuses it as it would any
    object, and :func:`validation_problems` says what was expected and what it was."""

    def __init__(self, value: Any, expected: str) -> None:
        self.value = value
        self.expected = expected

    def __repr__(self) -> str:
        text = json.dumps(self.value, default=str)
        return text if len(text) <= 60 else text[:60] + "..."


def _unbooled(value: Any) -> Any:
    if isinstance(value, bool):
        return Mistyped(value, "a number")
    return [_unbooled(v) for v in value] if isinstance(value, list | tuple) else value


def _holds_bool(value: Any) -> bool:
    if value is True or value is False:
        return True
    if type(value) is list or type(value) is tuple:
        for v in value:
            if v is True or v is False or ((type(v) is list or type(v) is tuple) and _holds_bool(v)):
                return True
    return False


_TYPED_FIELDS: dict[type, tuple[tuple[str, ...], tuple[str, ...]]] = {}


def _typed_fields(cls: type[BaseModel]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The fields whose type takes numbers (int, float) and nothing else that a JSON boolean or
    number could be (bool, Any, a model), and those that take only a boolean."""
    if cls not in _TYPED_FIELDS:

        def kinds(t: Any) -> set[str]:
            if t is bool:
                return {"bool"}
            if t is Any or (isinstance(t, type) and issubclass(t, BaseModel)):
                return {"other"}
            out = {"number"} if t in (int, float) else set()
            for arg in get_args(t):
                if not isinstance(arg, str | int | float):  # a Literal's values
                    out |= kinds(arg)
            return out

        found = {name: kinds(field.annotation) for name, field in cls.model_fields.items()}
        _TYPED_FIELDS[cls] = (tuple(n for n, k in found.items() if k == {"number"}),
                              tuple(n for n, k in found.items() if k == {"bool"}))
    return _TYPED_FIELDS[cls]


def _user_path(loc: tuple, kind: str = "") -> list:
    """The error's path as the user wrote it: without pydantic's union tags (``object.circle.radius``
    is the JSON key ``object.radius``; ``lengths.list[...]`` is ``lengths``; ``spec.dict[str,any]``
    is ``spec``). An unknown key (``extra_forbidden``) is kept whatever its name."""
    out: list = []
    for i, p in enumerate(loc):
        if out and p in DISCRIMINATED.get(str(out[-1]), ()):
            continue  # the discriminated union's tag
        last_key = kind == "extra_forbidden" and i == len(loc) - 1
        if isinstance(p, str) and not last_key and (_UNION_TAG.match(p) or p in _TYPE_TAGS):
            continue
        out.append(p)
    return out


#: a union branch's tag in an error's path: ``list[...]``, ``dict[str,any]``, ``function-after[...]``
_UNION_TAG = re.compile(r"^[a-z][a-z-]*\[.*\]$", re.S)
_TYPE_TAGS = frozenset({"str", "int", "float", "bool", "bytes", "none", "constrained-float", "constrained-int",
                        "constrained-str", "constrained-list"})
_PATH_IN_MESSAGE = re.compile(r"^([A-Za-z_]\w*(?:\.\w+)*): (.*)$", re.S)

#: the JSON type that pydantic's type errors ask for, in JSON's words (its own name Python's types
#: and the schema's classes: "a valid dictionary or instance of Hand", "a valid tuple")
_JSON_TYPE = {
    "dict_type": "a JSON object", "model_type": "a JSON object", "model_attributes_type": "a JSON object",
    "dataclass_type": "a JSON object", "string_type": "a string", "list_type": "an array",
    "tuple_type": "an array", "set_type": "an array", "float_type": "a number", "float_parsing": "a number",
    "int_type": "an integer", "int_parsing": "an integer", "bool_type": "a boolean", "bool_parsing": "a boolean",
}
#: the type errors whose pydantic message names Python (the others' messages are kept as they are)
_PYTHON_WORDED = frozenset({"dict_type", "model_type", "model_attributes_type", "dataclass_type", "tuple_type",
                            "set_type"})


#: characters of a caller's value echoed in an error message (or a log line) at most
ECHO_LIMIT = 60


def shown(value: str, limit: int = ECHO_LIMIT) -> str:
    """``value`` quoted for an error message or a log line, cut to ``limit`` characters (a
    70,000-character name is not sent back, nor logged, whole)."""
    return repr(value) if len(value) <= limit else repr(value[:limit]) + f"... ({len(value)} characters)"


def _problem(e: Any) -> tuple[str, str]:
    """One pydantic error as ``(field.path, rule)`` in the service's words: never a Python type, a
    class of the schema, the input's repr or a link to pydantic's pages."""
    kind = e.get("type", "")
    path = _user_path(tuple(e.get("loc", ())), kind)
    msg = e["msg"]
    ctx = e.get("ctx") or {}
    if kind == "extra_forbidden" and isinstance(e.get("input"), Misspelt):
        msg = f"{msg} (did you mean {e['input'].meant!r}?)"
    elif isinstance(e.get("input"), Mistyped):
        msg = f"Input should be {e['input'].expected} (got {e['input']!r})"
    elif kind in _PYTHON_WORDED:
        msg = f"Input should be {_JSON_TYPE[kind]}"
    elif kind in ("union_tag_invalid", "union_tag_not_found"):  # a discriminated union: name its tag field
        tags = DISCRIMINATED.get(str(path[-1]), ()) if path else ()
        expected = ctx.get("expected_tags") or ", ".join(f"'{t}'" for t in tags)
        path = [*path, str(ctx.get("discriminator", "")).strip("'")]
        msg = (f"Input should be one of {expected}" if kind == "union_tag_invalid"
               else f"Field required (one of {expected})")
    elif msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    loc = ".".join(str(p) for p in path) or "(root)"
    hit = _PATH_IN_MESSAGE.match(msg)
    if hit and (loc in ("(root)", "body") or hit.group(1).startswith(loc + ".")):
        loc, msg = hit.group(1), hit.group(2)
    return loc, msg


def validation_problems(errors: Any) -> list[tuple[str, str]]:
    """pydantic's errors (``ValidationError.errors()``) as ``(field.path, rule)`` pairs, one per
    problem: the branches of a union that all refused the value's type are one rule (``spec: Input
    should be a JSON object or a string``)."""
    out: list[tuple[str, str]] = []
    wanted: dict[str, list[str]] = {}  # field -> the JSON types its union's branches asked for
    for e in errors:
        loc, msg = _problem(e)
        kind = e.get("type", "")
        if kind in _JSON_TYPE or kind == "literal_error":
            want = _JSON_TYPE.get(kind) or str((e.get("ctx") or {}).get("expected", "")).replace(" or ", ", ")
            if loc in wanted:  # another branch of the same union
                wanted[loc].append(want)
                *first, last = dict.fromkeys(wanted[loc])
                i = next(i for i, (f, _m) in enumerate(out) if f == loc)
                out[i] = (loc, f"Input should be {', '.join(first)} or {last}" if first else out[i][1])
                continue
            wanted[loc] = [want]
        out.append((loc, msg))
    return out


def format_validation_error(err: ValidationError) -> str:
    """One line per problem: ``field.path: rule`` (:func:`validation_problems`). A rule checked
    across fields (a model validator) names its field at the start of its message: that path is
    the line's field (at the root, or under the validator's own place: ``object.free.angle`` under
    ``object``)."""
    return "\n".join(f"{loc}: {msg}" for loc, msg in validation_problems(err.errors()))


def error_text(exc: ValueError) -> str:
    """A ValueError's message for a caller: a ValidationError as :func:`format_validation_error`
    (its ``str`` shows the input's repr, the model's name and a link to pydantic's pages)."""
    return format_validation_error(exc) if isinstance(exc, ValidationError) else str(exc)
