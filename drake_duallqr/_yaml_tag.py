"""A variant written in the scenario's YAML with its tag and only some fields
(:mod:`drake_duallqr.scenario.yaml_text` writes it). Apart from the scenario package so
that what only names variants (the CLI's help lists the ablation's) imports no pydrake:
the scenario holds pydrake's config structs."""

from __future__ import annotations

import dataclasses

__all__ = ["Tag"]


@dataclasses.dataclass(frozen=True)
class Tag:
    """A variant written with its tag and only the given fields: ``Tag("ServoArm", servoj=None)``."""

    name: str
    fields: dict

    def __init__(self, name: str, **fields):
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "fields", fields)
