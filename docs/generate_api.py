"""Write docs/API.md, the API reference, from the package's docstrings.

Every module of ``pets_usd`` (but the command modules, whose reference is ``--help``, and the
two entry scripts) is imported; its public names are its ``__all__`` or, without one, the
classes, functions and constants it defines whose names do not start with ``_``. For each
the reference gives the signature and the docstring's summary paragraph; classes list their
public methods and properties. Nothing is written by hand: change a docstring, then run

    python docs/generate_api.py          # rewrite docs/API.md
    python docs/generate_api.py --check  # exit 1 when docs/API.md is stale (what the test does)
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / "docs" / "API.md"

#: Modules left out: the commands (``pets-usd COMMAND --help`` is their reference) and the scripts.
EXCLUDED = ("pets_usd.cli.commands", "pets_usd.cli.__main__", "pets_usd.usd.plugins.generate_schema")

HEADER = """# pets-usd API reference

Generated from the docstrings by `docs/generate_api.py`; do not edit by hand (run
`python docs/generate_api.py` after changing a docstring; a test fails while this file is stale).
Conventions: the canonical frame is Y-up, metres, the animal facing +Z; rotations act on column
vectors; rigid transforms are [..., 4, 4] with the translation in the last column. Commands:
`pets-usd COMMAND --help`.
"""


def module_names() -> list[str]:
    """Every documented module of the package, packages before their modules, sorted."""
    import pets_usd

    names = ["pets_usd"]
    for info in pkgutil.walk_packages(pets_usd.__path__, "pets_usd."):
        if any(info.name == x or info.name.startswith(x + ".") for x in EXCLUDED):
            continue
        names.append(info.name)
    return sorted(names)


def summary(obj) -> str:
    """The docstring's first paragraph on one line ('' without a docstring)."""
    doc = inspect.getdoc(obj) or ""
    first = doc.strip().split("\n\n")[0]
    return " ".join(first.split())


def signature(obj) -> str:
    """``(args)`` with defaults, without annotations (the docstrings give the types) or memory addresses."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return "(...)"
    params = [p.replace(annotation=inspect.Parameter.empty, default=_short(p.default)) for p in sig.parameters.values()]
    text = str(sig.replace(parameters=params, return_annotation=inspect.Signature.empty))
    return re.sub(r" at 0x[0-9a-fA-F]+", "", text)


class _Shown:
    """A default shown by name: a config instance as ``ClassName()``, not its whole nested repr."""

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return self.text


def _short(default):
    import dataclasses

    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        return _Shown(f"{type(default).__name__}(...)")
    return default


def value(obj) -> str:
    """`` = repr`` for short plain constants and ``Literal`` types ('' for anything machine-dependent)."""
    if isinstance(obj, (bool, int, float, str, tuple)) or type(obj).__module__ == "typing":
        if isinstance(obj, float) and not isinstance(obj, bool):
            obj = float(obj)  # a numpy scalar's repr depends on numpy's print options
        text = repr(obj).replace("typing.", "")
        return f" = {text}" if len(text) <= 100 and " at 0x" not in text else ""
    return ""


def public_names(module, assigned: set[str]) -> list[str]:
    """``__all__``, or the public classes, functions and upper-case constants the module defines."""
    if hasattr(module, "__all__"):
        return list(module.__all__)
    names = []
    for name, obj in vars(module).items():
        if name.startswith("_"):
            continue
        if inspect.isclass(obj) or inspect.isfunction(obj):
            if getattr(obj, "__module__", None) == module.__name__:
                names.append(name)
        elif name.isupper() and name in assigned:
            names.append(name)
    return names


def _class_members(cls) -> list[str]:
    lines = []
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if inspect.isfunction(member):
            lines.append(f"  - `{name}{signature(member)}`: {summary(member)}".rstrip(": "))
        elif isinstance(member, property) or type(member).__name__ == "cached_property":
            lines.append(f"  - `{name}` (property): {summary(member)}".rstrip(": "))
    return lines


def assignments(module) -> dict[str, str]:
    """Names assigned at the module's top level -> their ``#:`` comment ('' without), as Sphinx reads them."""
    try:
        source = inspect.getsource(module)
    except (OSError, TypeError):
        return {}
    out: dict[str, str] = {}
    comment: list[str] = []
    for line in source.splitlines():
        if line.startswith("#:"):
            comment.append(line[2:].strip())
            continue
        match = re.match(r"([A-Za-z_][A-Za-z0-9_]*)\s*(:[^=]*)?=", line)
        if match:
            out[match.group(1)] = " ".join(comment)
        comment = []
    return out


def document(module_name: str) -> list[str]:
    """The Markdown lines of one module."""
    module = importlib.import_module(module_name)
    comments = assignments(module)
    lines = [f"## `{module_name}`", ""]
    if summary(module):
        lines += [summary(module), ""]
    for name in public_names(module, set(comments)):
        obj = getattr(module, name, None)
        if type(obj).__module__ == "typing" or not callable(obj):
            note = comments.get(name, "")
            lines.append(f"- `{name}{value(obj)}`" + (f": {note}" if note else ""))
        elif inspect.ismodule(obj):
            lines.append(f"- module `{obj.__name__}`: {summary(obj)}".rstrip(": "))
        elif inspect.isclass(obj):
            lines.append(f"- class `{name}{signature(obj)}`: {summary(obj)}".rstrip(": "))
            lines += _class_members(obj)
        else:
            lines.append(f"- `{name}{signature(obj)}`: {summary(obj)}".rstrip(": "))
    return lines + [""]


def render() -> str:
    """The whole of docs/API.md."""
    lines = [HEADER]
    for name in module_names():
        lines += document(name)
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 when docs/API.md differs from the docstrings")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = OUTPUT.read_text(encoding="utf-8") if OUTPUT.is_file() else ""
        if current != text:
            print(f"{OUTPUT} is stale: run python docs/generate_api.py", file=sys.stderr)
            return 1
        return 0
    OUTPUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUTPUT} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
