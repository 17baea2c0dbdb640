"""The schema of every setting: one row per setting, written once (pure, no rclpy).

A ``Setting`` is one row of a declarative table: name, kind, default, range or choices, unit and
a one-line description. The scenario families are frozen dataclasses whose fields carry their
row (``setting(...)`` as the field's default, ``rows(cls)`` reads them back), e.g.::

    @dataclass(frozen=True)
    class GuidanceSpec:
        correction_gain: float = setting(0.0, "gain k steering back onto the LOS", unit="1/s",
                                         low=0.0)

From these rows are derived, and nowhere else written: the scenario loader's conversion and
its dotted-key errors (``Setting.convert``), each node's ``ros_params.Param`` rows and
descriptors (``ros_params.param_of``), the observer's config objects (they hold the specs),
the scenario -> node parameters generation (``params.py``) and the parameter tables of
docs/parameters.md (``table``). A row without a default (``REQUIRED``) must be given in a
scenario file; a node started bare uses its ``node_default``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

#: The field metadata key under which a dataclass field keeps its row.
METADATA_KEY = "setting"
#: ``floats``: a list of numbers (a node: a double array, empty for none); ``path``: a file name
#: (a string; the scenario loader resolves a relative one against the scenario file's folder).
KINDS = ("float", "int", "bool", "str", "point", "points", "names", "floats", "path")


class SettingError(ValueError):
    """A value is invalid for its setting; the message starts with the (dotted) key."""


class _Required:
    """The default of a setting that a scenario file must give."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()

#: The float spellings with an exponent that YAML 1.1 (PyYAML) takes for strings but a user
#: writes as numbers, as YAML 1.2 and Python read them: 2e-3, 1E12, 1.5e3, .5e-2.
EXPONENT_FLOAT = re.compile(r"^[-+]?(?:\d+(?:\.\d*)?|\.\d+)[eE][-+]?\d+$")


@dataclass(frozen=True)
class Setting:
    """One setting. ``low``/``high`` bound a number (``low_open``: strictly above ``low``);
    ``optional``: None is a value (``none_as`` is how a ROS parameter, which has no None,
    spells it); ``check`` adds a rule of its own (returns the problem, or None)."""

    description: str
    kind: str = "float"
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    optional: bool = False
    none_as: Any = None
    node_default: Any = None  # the ROS parameter's default when the row has none to give
    default_text: str = ""  # a default the loader computes (``sensor_<i + 1>``)
    check: Callable[[Any], str | None] | None = None
    name: str = ""
    default: Any = REQUIRED

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise TypeError(f"setting {self.name}: unknown kind {self.kind!r}")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def text(self) -> str:
        """The description with its unit: ``the CT model's turn-rate random walk [rad/s^2]``."""
        return f"{self.description} [{self.unit}]" if self.unit else self.description

    def ros_default(self) -> Any:
        """The value a node declares by default (ROS types: a list for a point, a number for
        None)."""
        if self.node_default is not None:
            return self.node_default
        value = self.default
        if value is None:
            return [] if self.kind == "floats" else self.none_as
        if self.kind in ("point", "floats"):
            return [float(v) for v in value]
        return value

    def to_ros(self, value: Any) -> Any:
        """A spec's value as a node parameter (None -> ``none_as``, tuples -> lists)."""
        if value is None:
            return [] if self.kind == "floats" else self.none_as
        if self.kind in ("point", "floats"):
            return [float(v) for v in value]
        if self.kind == "points":
            return [float(c) for p in value for c in p]
        return value

    def from_ros(self, value: Any) -> Any:
        """A node parameter's value as the spec holds it (``none_as`` -> None, lists ->
        tuples; an empty list of ``floats`` -> None)."""
        if self.kind == "floats":
            return None if self.optional and not len(value) else tuple(float(v) for v in value)
        if self.optional and self.none_as is not None and value == self.none_as:
            return None
        if self.kind == "point" and len(value) == 2:
            return (float(value[0]), float(value[1]))
        if self.kind == "float" and not isinstance(value, bool):
            return float(value)
        return value

    # ------------------------------------------------------------------ checks
    def range_text(self) -> str:
        """``> 0``, ``(0, 1)``, ``[0, 1000]``, ``one of: ncv, imm``; empty when unbounded."""
        if self.choices:
            return "one of: " + ", ".join(self.choices)
        if self.low is not None and self.high is not None:
            return (
                f"{'(' if self.low_open else '['}{_num(self.low)}, "
                f"{_num(self.high)}{')' if self.high_open else ']'}"
            )
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {_num(self.low)}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {_num(self.high)}"
        return ""

    def problem(self, value: Any) -> str | None:
        """Why a value of the right kind is invalid, or None."""
        if value is None:
            return None if self.optional else "must be given"
        if isinstance(value, float) and not math.isfinite(value):
            return f"must be finite, got {value!r}"
        if self.kind == "point" and (
            len(value) != 2 or not all(math.isfinite(float(v)) for v in value)
        ):
            return f"must be [x, y], two finite numbers, got {list(value)!r}"
        if self.kind == "floats":
            return self._items_problem(value)
        if self.choices is not None and (not isinstance(value, str) or value not in self.choices):
            return f"expected one of {', '.join(self.choices)}, got {value!r}"
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            bound = self._bound_problem(value)
            if bound:
                return f"{bound}, got {value!r}"
        return self.check(value) if self.check else None

    def _items_problem(self, values: Any) -> str | None:
        """The first invalid item of a list of numbers (``floats``), or None."""
        for i, value in enumerate(values):
            if not math.isfinite(value):
                return f"item [{i}] must be finite, got {value!r}"
            bound = self._bound_problem(value)
            if bound:
                return f"item [{i}] {bound}, got {value!r}"
        return self.check(tuple(values)) if self.check else None

    def _bound_problem(self, value: float) -> str | None:
        low, high = self.low, self.high
        below = low is not None and (value <= low if self.low_open else value < low)
        above = high is not None and (value >= high if self.high_open else value > high)
        if not (below or above):
            return None
        if self.kind == "int":
            if below:
                return f"expected an integer >= {_num(low)}"
            return f"at most {_num(high)}{' ' + self.unit if self.unit else ''}"
        if low is not None and high is not None:
            return f"must be in {self.range_text()}"
        if below:
            return f"must be {'>' if self.low_open else '>='} {_num(low)}"
        return f"must be {'<' if self.high_open else '<='} {_num(high)}"

    def convert(self, key: str, value: Any) -> Any:
        """A scenario file's value, converted to the spec's type and checked; SettingError
        naming ``key`` when it is not valid."""
        if value is None and self.optional:
            return None
        converted = _CONVERTERS[self.kind](key, value)
        problem = self.problem(converted)
        if problem:
            raise SettingError(f"{key}: {problem}")
        return converted


def _num(value: float | None) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


# --------------------------------------------------------------------------- converters
def to_float(key: str, value: Any) -> float:
    """A number: an int or a float, never a bool or a string."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SettingError(f"{key}: expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:
        raise SettingError(f"{key}: number out of range") from None
    if not math.isfinite(value):
        raise SettingError(f"{key}: must be finite, got {value!r}")
    return value


def _int(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SettingError(f"{key}: expected an integer, got {value!r}")
    return int(value)


def _bool(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise SettingError(f"{key}: expected true or false, got {value!r}")
    return value


def _str(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise SettingError(f"{key}: expected a non-empty string, got {value!r}")
    return value


def to_point(key: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise SettingError(f"{key}: expected [x, y], got {value!r}")
    return (to_float(f"{key}[0]", value[0]), to_float(f"{key}[1]", value[1]))


def _points(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        raise SettingError(f"{key}: expected a list of at least two [x, y] points, got {value!r}")
    return tuple(to_point(f"{key}[{i}]", p) for i, p in enumerate(value))


def _floats(key: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise SettingError(f"{key}: expected a non-empty list of numbers, got {value!r}")
    return tuple(to_float(f"{key}[{i}]", v) for i, v in enumerate(value))


def _names(key: str, value: Any) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)):
        raise SettingError(f"{key}: expected a list of names, got {value!r}")
    return tuple(_str(f"{key}[{i}]", v) for i, v in enumerate(value))


_CONVERTERS: dict[str, Callable[[str, Any], Any]] = {
    "float": to_float,
    "int": _int,
    "bool": _bool,
    "str": _str,
    "point": to_point,
    "points": _points,
    "names": _names,
    "floats": _floats,
    "path": _str,
}


# --------------------------------------------------------------------------- rows
def setting(default: Any, description: str, **row: Any) -> Any:
    """A dataclass field that carries its row: ``x: float = setting(0.1, "...", low=0.0)``.
    ``default`` REQUIRED makes the field required (no default in the dataclass either)."""
    if "kind" not in row:
        row["kind"] = _kind_of(default if default is not REQUIRED else row.get("node_default"))
    meta = {METADATA_KEY: Setting(description, **row)}
    if default is REQUIRED:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, str):
        return "str"
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return "point"
    return "float"


def rows(cls: type) -> tuple[Setting, ...]:
    """The rows of a spec dataclass, in field order, each with its field's name and default
    (read now, so a changed default shows everywhere)."""
    out = []
    for f in dataclasses.fields(cls):
        row = f.metadata.get(METADATA_KEY)
        if row is None:
            continue
        default = f.default if f.default is not dataclasses.MISSING else REQUIRED
        out.append(dataclasses.replace(row, name=f.name, default=default))
    return tuple(out)


def row(cls: type, name: str) -> Setting:
    """The row of one field of a spec dataclass."""
    for candidate in rows(cls):
        if candidate.name == name:
            return candidate
    raise KeyError(f"{cls.__name__} has no setting {name!r}")


def table(settings: Iterable[Setting]) -> str:
    """A markdown table of rows: name, type, default, range or choices, unit, description."""
    lines = [
        "| name | type | default | range | unit | description |",
        "|---|---|---|---|---|---|",
    ]
    for s in settings:
        if s.default_text:
            default = s.default_text
        else:
            default = "required" if s.required else default_text(s.default)
        kind = s.kind + (" or none" if s.optional and s.default is None else "")
        text = s.description.replace("|", "\\|")
        lines.append(f"| `{s.name}` | {kind} | {default} | {s.range_text()} | {s.unit} | {text} |")
    return "\n".join(lines) + "\n"


def default_text(value: Any) -> str:
    """A default as the tables show it: `0.1`, `true`, `[0.0, 0.0]`, none."""
    if value is None:
        return "none"
    if value == "":
        return '`""`'
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, float):
        return f"`{value!r}`"
    return f"`{value}`"
