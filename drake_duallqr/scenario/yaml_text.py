"""Python values written as the scenario's YAML, for :meth:`Scenario.with_yaml
<drake_duallqr.scenario.Scenario.with_yaml>`: the one override language, which the
command line's flags and the experiments' tasks write their settings in.

:func:`yaml_text` writes one value as flow YAML that reads back as exactly that value:
strings always double-quoted (``"yes"``, ``"null"``, ``"1.5"`` stay strings), floats as
``repr`` (which round-trips; ``1e-300`` as ``1.0e-300``, a YAML 1.1 float, and
``-0.0`` keeps its sign), ``None`` as ``null``; a variant's dataclass (an arm, a target,
a cup) with its tag, ``!ServoArm {...}``, every other dataclass as a plain mapping. A
:class:`Tag` writes a variant with only some fields, the rest taken from what the text
is written over when the variant is the same (pydrake's loader), e.g.
``{"arm": Tag("ServoArm", servoj=None)}`` is ``{arm: !ServoArm {servoj: null}}``.
Pure Python: nothing here imports pydrake or PyYAML.
"""

import dataclasses
import math
import numbers
import re

from drake_duallqr._yaml_tag import Tag
from drake_duallqr.scenario.variants import VARIANT_NAMES, BellowsCupParameters, CupParameters

__all__ = ["Tag", "yaml_text"]

#: The dataclasses a scenario holds in a union field, so written with their tag.
TAGGED = tuple(c for variants in VARIANT_NAMES.values() for c in variants.values()) + (
    CupParameters,
    BellowsCupParameters,
)
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
# Words YAML 1.1 reads as a boolean or null: never written as a bare key.
_SPECIAL = {"y", "n", "yes", "no", "on", "off", "true", "false", "null"}


def yaml_text(value) -> str:
    """``value`` as one line of flow YAML (module docstring); TypeError for anything else."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return _float(float(value))
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Tag):
        return f"!{value.name} {_mapping(value.fields)}"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
        return f"!{type(value).__name__} {_mapping(fields)}" if isinstance(value, TAGGED) else _mapping(fields)
    if isinstance(value, dict):
        return _mapping(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(yaml_text(v) for v in value) + "]"
    raise TypeError(f"cannot write a {type(value).__name__} as scenario YAML: {value!r}")


def _mapping(d: dict) -> str:
    return "{" + ", ".join(f"{_key(k)}: {yaml_text(v)}" for k, v in d.items()) + "}"


def _key(k) -> str:
    if not isinstance(k, str):
        raise TypeError(f"a scenario YAML key must be a string, got {k!r}")
    return k if _PLAIN_KEY.fullmatch(k) and k.lower() not in _SPECIAL else _string(k)


def _float(x: float) -> str:
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    r = repr(x)
    if "." not in r:  # 1e-300: YAML 1.1 reads a float only with a dot
        mantissa, e, exponent = r.partition("e")
        r = f"{mantissa}.0{e}{exponent}"
    return r


def _string(s: str) -> str:
    """Double-quoted: printable ASCII as itself, everything else escaped by code point."""
    out = []
    for ch in s:
        c = ord(ch)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 0x20 <= c < 0x7F:
            out.append(ch)
        elif c <= 0xFF:
            out.append(f"\\x{c:02x}")
        elif c <= 0xFFFF:
            out.append(f"\\u{c:04x}")
        else:
            out.append(f"\\U{c:08x}")
    return '"' + "".join(out) + '"'
