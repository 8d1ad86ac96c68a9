"""The pieces every TOML description's pydantic schema is built from.

Every description (rigs, rotary motors, washout filters) is validated by a
pydantic model derived from :class:`Spec`: strict types (``true`` or ``"0.6"``
is not a number), no unknown fields, finite numbers.  A number with a physical
meaning is a ``float`` annotated with :func:`ranged` (``Annotated[float,
ranged(lo, hi, unit, reason)]``): its range and the reason for it are written
where the field is declared, and a value outside it is refused with both
(``must be between 0.001 and 1000 m/s (why), got 1e+300``).

:func:`validate` runs a model and turns pydantic's first complaint into one
line naming the field, ``where: field.path: what is wrong``; :func:`one_line`
is that formatter, the only one in the package.  An unknown key is reported
with the nearest known key at its place (``did you mean 'platform_radius'?``),
and before a missing field it is probably a misspelling of.
"""

from __future__ import annotations

import difflib
import math
import re
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, TypeGuard, TypeVar, cast

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    GetJsonSchemaHandler,
    PlainValidator,
    ValidationError,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema, ErrorDetails, PydanticCustomError

from motionbase.errors import ConfigError

__all__ = [
    "FiniteFloat",
    "NonNegativeFloat",
    "PositiveFloat",
    "Range",
    "RangeValidator",
    "Spec",
    "Vector3",
    "one_line",
    "per_item",
    "ranged",
    "validate",
]

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vector3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]


class Spec(BaseModel):
    """Base of every description schema: strict, closed, immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


SpecT = TypeVar("SpecT", bound=BaseModel)


# ----------------------------------------------------------------------------- numbers with a physical range


def _is_number(value: object) -> TypeGuard[int | float]:
    # TOML's true/false are Python bools, which are ints: a bool is not a number here.
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass(frozen=True)
class Range:
    """A physical range ``[lo, hi]`` (either end open) with its unit and the reason for it.

    Calling it validates one TOML value: a number (int or float, not a bool or
    a string), finite, inside the range; it returns the value as a float.
    """

    lo: float
    hi: float
    unit: str
    reason: str
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, v: float) -> bool:
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return above and below

    def describe(self) -> str:
        """``between 0.001 and 1000 m/s`` (``greater than 0 and at most 100 m`` for an open end)."""
        unit = f" {self.unit}" if self.unit else ""
        if not (self.lo_open or self.hi_open):
            return f"between {self.lo:g} and {self.hi:g}{unit}"
        low = f"greater than {self.lo:g}" if self.lo_open else f"at least {self.lo:g}"
        high = f"less than {self.hi:g}" if self.hi_open else f"at most {self.hi:g}"
        return f"{low} and {high}{unit}"

    def __call__(self, value: object) -> float:
        if not _is_number(value):
            raise PydanticCustomError("float_type", "must be a number")
        v = float(value)
        if not math.isfinite(v):
            raise PydanticCustomError("not_finite", "must be a finite number, got {value}", {"value": f"{v:g}"})
        if not self.contains(v):
            raise PydanticCustomError("out_of_range", "{text}", {"text": self.refusal(v)})
        return v

    def refusal(self, v: float) -> str:
        return f"must be {self.describe()} ({self.reason}), got {v:g}"


class RangeValidator(PlainValidator):
    """The validator :func:`ranged` returns: a :class:`~pydantic.PlainValidator` calling a :class:`Range`.

    Its JSON schema has the range and its reason as the description.
    """

    __slots__ = ()

    @property
    def range(self) -> Range:
        return cast(Range, self.func)

    def __get_pydantic_json_schema__(self, core_schema: CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        schema = handler(core_schema)
        rng = self.range
        schema["description"] = f"{rng.describe()}: {rng.reason}"
        return schema


def ranged(
    lo: float, hi: float, unit: str, reason: str, *, lo_open: bool = False, hi_open: bool = False
) -> RangeValidator:
    """The metadata restricting a float field to a physical range, with the reason for the range.

    Written as ``Annotated[float, ranged(lo, hi, unit, reason)]``.

    Parameters
    ----------
    lo, hi : float
        Bounds, included unless ``lo_open`` / ``hi_open``.
    unit : str
        The unit the field is written in (``"m/s"``; ``""`` for a ratio).
    reason : str
        Why a value outside is not physical (shown in the error and kept as the
        description in the field's JSON schema).

    Examples
    --------
    >>> class Actuator(Spec):
    ...     max_velocity: Annotated[float, ranged(1e-3, 1e3, "m/s", "a unit slip beyond")]
    >>> try:
    ...     Actuator.model_validate({"max_velocity": 1e300})
    ... except ValidationError as err:
    ...     print(one_line(err))
    max_velocity: must be between 0.001 and 1000 m/s (a unit slip beyond), got 1e+300
    """
    return RangeValidator(Range(lo, hi, unit, reason, lo_open, hi_open))


def per_item(number: Any, count: int, what: str, not_a_number: str | None = None) -> BeforeValidator:
    """The metadata of a list of ``count`` numbers of type ``number``, or one number standing for all of them.

    Written as ``Annotated[list[number], per_item(number, count, what)]``; ``number``
    is a ranged float (``Annotated[float, ranged(...)]``).

    ``what`` says what the items are (``"one per actuator"``, ``"x, y, z"``).
    A single number is checked as such (its error names the field itself);
    in a list, each item's error names its index (``field.3``).  A value that
    is neither (a string, ``true``) gets ``not_a_number`` if given, else "must
    be a number".  The value is always the list.
    """
    rng = next(cast(Range, m.func) for m in typing.get_args(number)[1:] if isinstance(m, PlainValidator))

    def spread(value: object) -> object:
        if not isinstance(value, list):
            if not_a_number is not None and not _is_number(value):
                raise PydanticCustomError("item_count", "{text}", {"text": not_a_number})
            return [rng(value)] * count
        if len(value) != count:
            raise PydanticCustomError(
                "item_count",
                "must be {count} numbers ({what}) or one for all, got {n}",
                {"count": count, "what": what, "n": len(value)},
            )
        return value

    return BeforeValidator(spread)


# ----------------------------------------------------------------------------- one-line errors

_MESSAGES = {
    "missing": "missing required field",
    "extra_forbidden": "unknown field",
    "float_type": "must be a number",
    "int_type": "must be a whole number",
    "string_type": "must be a string",
    "list_type": "must be a list",
    "dict_type": "must be a table",
    "model_type": "must be a table",
    "bool_type": "must be true or false",
    "finite_number": "must be a finite number",
}

# Location parts pydantic inserts for union branches and validator wrappers (``constrained-float``,
# ``function-after[...]``, ``list[...]``, ``float``) and the model/tag names of a union (``...Spec``):
# none of them is a key a user wrote.
_INTERNAL = re.compile(
    r"^(?:(?:constrained|function|tagged|lax|json|is|chain|default|nullable|union|literal|list|dict|tuple|set)[-\[].*"
    r"|float|int|str|bool|none|\w*Spec)$"
)


def _user_path(loc: tuple, *, keep_last: bool) -> list[str]:
    parts = [str(p) for p in loc]
    last = parts[-1:] if keep_last else []
    body = parts[:-1] if keep_last else parts
    return [p for p in body if not _INTERNAL.match(p)] + last


def _models_in(annotation: Any) -> list[tuple[type[BaseModel], frozenset[str]]]:
    """The models an annotation can hold (through Annotated, unions, lists), each with its union tags."""
    out: list[tuple[type[BaseModel], frozenset[str]]] = []
    tags: set[str] = set()
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        inner, *meta = typing.get_args(annotation)
        tags = {m.tag for m in meta if type(m).__name__ == "Tag"}
        return [(m, t | tags) for m, t in _models_in(inner)]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [(annotation, frozenset())]
    if origin is typing.Union or origin is types.UnionType or origin in (list, tuple, dict):
        for arg in typing.get_args(annotation):
            out.extend(_models_in(arg))
    return out


def _known_fields(model: type[BaseModel], loc: tuple) -> list[str]:
    """The field names of the table at ``loc`` (the location of an unknown key, without the key)."""
    candidates: list[tuple[type[BaseModel], frozenset[str]]] = [(model, frozenset())]
    for part in loc:
        if not isinstance(part, str):
            continue  # a list index: _models_in looked through the list already
        chosen = [c for c in candidates if part == c[0].__name__ or part in c[1]]
        if chosen:
            candidates = chosen
            continue
        inside = [c for c in candidates if part in c[0].model_fields]
        if inside:
            candidates = [m for c in inside for m in _models_in(c[0].model_fields[part].annotation)]
    names: list[str] = []
    for m, _ in candidates:
        names.extend(n for n in m.model_fields if n not in names)
    return names


def _unknown_key_message(key: str, known: list[str]) -> str:
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    if close:
        return f"unknown field (did you mean {close[0]!r}?)"
    if known:
        return f"unknown field (expected one of {', '.join(known)})"
    return "unknown field"


def _first_error(errors: list[ErrorDetails]) -> ErrorDetails:
    """Pydantic's first complaint, except that a key that is probably a misspelt missing field goes first."""
    first = errors[0]
    if first["type"] == "missing":
        parent, name = first["loc"][:-1], str(first["loc"][-1])
        for e in errors:
            if (
                e["type"] == "extra_forbidden"
                and e["loc"][:-1] == parent
                and difflib.get_close_matches(str(e["loc"][-1]), [name], n=1, cutoff=0.6)
            ):
                return e
    return first


def one_line(err: ValidationError, model: type[BaseModel] | None = None) -> str:
    """``field.path: message`` for pydantic's first complaint.

    Union branch names and validator wrappers that pydantic inserts into the
    location (``ParametricGeometrySpec``, ``constrained-float``,
    ``function-after[...]``, ``list[...]``, ``float``) are dropped so that the
    path is the one a user wrote in the file.  With the ``model`` that was
    validated, an unknown key names the nearest known key of its table.

    Examples
    --------
    >>> from pydantic import ValidationError
    >>> class Motor(Spec):
    ...     R_a: PositiveFloat
    >>> try:
    ...     Motor.model_validate({"R_a": -5.0})
    ... except ValidationError as err:
    ...     print(one_line(err))
    R_a: Input should be greater than 0
    >>> try:
    ...     Motor.model_validate({"R_a": 5.0, "R_b": 1.0})
    ... except ValidationError as err:
    ...     print(one_line(err, Motor))
    R_b: unknown field (did you mean 'R_a'?)
    """
    e = _first_error(err.errors())
    extra = e["type"] == "extra_forbidden"
    loc = _user_path(e["loc"], keep_last=extra)
    path = ".".join(loc) or "(top level)"
    msg = _MESSAGES.get(e["type"], e["msg"])
    if extra and model is not None:
        msg = _unknown_key_message(loc[-1], _known_fields(model, tuple(e["loc"][:-1])))
    if e["type"] == "value_error":
        msg = str(e["msg"]).removeprefix("Value error, ")
    # A model-level check names the field it is about as "field: message".
    field, sep, rest = msg.partition(": ")
    if sep and field.isidentifier() and e["type"] not in _MESSAGES:
        return f"{path}.{field}: {rest}" if loc else f"{field}: {rest}"
    return f"{path}: {msg}"


def validate(model: type[SpecT], data: object, where: str, prefix: str = "") -> SpecT:
    """``model.model_validate(data)``, a failure raised as a one-line :class:`ConfigError`.

    ``prefix`` is the path of ``data`` inside its file (``"geometry."``) when
    only a part of the document is validated.

    Raises
    ------
    ConfigError
        ``where: prefix.field.path: what is wrong``.
    """
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(f"{where}: {prefix}{one_line(err, model)}") from None
