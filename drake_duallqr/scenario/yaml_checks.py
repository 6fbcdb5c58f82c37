"""A scenario file's YAML around pydrake's typed load: first read as plain data (to find
its preset, refuse what is not one mapping and any key given twice), then pydrake's
errors put in one readable line. Used by :meth:`drake_duallqr.scenario.Scenario.from_yaml`
and the presets; PyYAML is imported only when a file is read.
"""

import dataclasses
import re

from drake_duallqr.scenario.variants import VARIANT_NAMES

__all__ = ["read_mapping", "yaml_error"]


def read_mapping(text: str, where: str) -> dict:
    """The YAML ``text`` as plain data, the variants' tags (``!ServoArm``) read as plain
    mappings; a ValueError naming ``where`` for invalid YAML, a repeated key, an empty
    file or anything but a mapping."""
    import yaml

    class _Duplicate(yaml.YAMLError):
        pass

    class _Loader(yaml.SafeLoader):  # variants' tags (!ServoArm) as plain mappings; a repeated key refused
        def construct_mapping(self, node, deep=False):  # (YAML itself keeps the last one without a word)
            keys = [self.construct_object(k, deep=True) for k, _ in node.value]
            for i, (k, _) in enumerate(node.value):
                if keys[i] in keys[:i]:
                    raise _Duplicate(
                        f"{where}: '{keys[i]}' is given twice (line {k.start_mark.line + 1}); give each field once"
                    )
            return super().construct_mapping(node, deep=deep)

    _Loader.add_multi_constructor(
        "!",
        lambda loader, suffix, node: (
            loader.construct_mapping(node, deep=True) if isinstance(node, yaml.MappingNode) else None
        ),
    )
    try:
        raw = yaml.load(text, Loader=_Loader)
    except _Duplicate as exc:
        raise ValueError(str(exc)) from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{where}: not valid YAML ({type(exc).__name__})") from None
    if raw is None:
        raise ValueError(f"{where}: the file is empty (expected a mapping of scenario fields)")
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping of scenario fields, got {type(raw).__name__}")
    return raw


def yaml_error(exc: Exception) -> str:
    """pydrake's loader error as one readable line."""
    text = re.sub(r"<class '(?:[\w]+\.)*(\w+)'>", r"\1", str(exc).splitlines()[0] if str(exc) else "")
    names = set(re.findall(r"'(\w+)'", text)) if "unknown to the schema" in text else set()
    for name, variants in VARIANT_NAMES.items():
        for cls in variants.values():
            if names & {f.name for f in dataclasses.fields(cls)}:
                return f"{text} (a variant's fields need its tag, e.g. {name}: !{cls.__name__} {{...}})"
    if isinstance(exc, (AssertionError, TypeError)):
        return f"a value has the wrong shape for its field ({type(exc).__name__}: {text})"
    return text
