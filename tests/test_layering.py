"""The import rules of docs/architecture.md that keep the three robot paths apart: `collect` imports nothing
from `teleop`, and `vla` uses only `collect`'s dataset layout (`collect.layout`), never `collect`'s loops
nor `teleop`. Every import of every module counts, function-level ones included."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "omniclone"


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, dotted module) for every import in a file, at any depth; `from a import b` gives `a.b`
    (b may be a module), relative imports resolved against the file's package."""
    package = ".".join(("omniclone", *path.relative_to(PACKAGE).with_suffix("").parts[:-1]))
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parent, base] if base else parent)
            found.extend((node.lineno, f"{base}.{alias.name}") for alias in node.names)
    return found


def violations(folder: str, allowed) -> list[str]:
    out = []
    for path in sorted((PACKAGE / folder).rglob("*.py")):
        for line, module in imported_modules(path):
            reason = allowed(module)
            if reason:
                out.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {module}: {reason}")
    return out


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def collect_rule(module: str) -> str | None:
    if _within(module, "omniclone.teleop"):
        return "collect imports nothing from teleop (move what it needs into omniclone.runtime)"
    return None


def vla_rule(module: str) -> str | None:
    if _within(module, "omniclone.collect") and not _within(module, "omniclone.collect.layout"):
        return "vla uses only collect.layout of collect"
    if _within(module, "omniclone.teleop"):
        return "vla imports nothing from teleop (shared pieces live in omniclone.runtime)"
    return None


def test_import_parser_sees_function_level_and_relative_imports(tmp_path, monkeypatch):
    fake = tmp_path / "omniclone"
    (fake / "collect").mkdir(parents=True)
    (fake / "collect" / "x.py").write_text(
        "import numpy\nfrom . import layout\n\ndef f():\n    from omniclone.teleop.wire import decode\n    import omniclone.teleop\n"
    )
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    assert imported_modules(fake / "collect" / "x.py") == [
        (1, "numpy"), (2, "omniclone.collect.layout"), (5, "omniclone.teleop.wire.decode"), (6, "omniclone.teleop")]
    assert violations("collect", collect_rule) == [
        "omniclone/collect/x.py:5 imports omniclone.teleop.wire.decode: collect imports nothing from teleop (move what it needs into omniclone.runtime)",
        "omniclone/collect/x.py:6 imports omniclone.teleop: collect imports nothing from teleop (move what it needs into omniclone.runtime)",
    ]
    assert vla_rule("omniclone.collect.layout.GROUPS") is None
    assert vla_rule("omniclone.collect.control_loop") and vla_rule("omniclone.collect") and vla_rule("omniclone.teleop.reference")


@pytest.mark.parametrize(("folder", "rule"), [("collect", collect_rule), ("vla", vla_rule)])
def test_package_keeps_its_import_rule(folder, rule):
    bad = violations(folder, rule)
    assert not bad, "\n".join(bad)
