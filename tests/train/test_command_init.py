"""`MotionLibraryCommand.__init__` skips mjlab's `MotionCommand.__init__` (which would load one motion file with
`MotionLoader` and set up mjlab's own adaptive-sampling state) and sets the state by hand. This guard reads
both classes' sources and fails, naming the attribute and the mjlab version, when mjlab's command sets up or
reads an attribute that ours does not."""

from __future__ import annotations

import ast
import importlib.metadata
import inspect
import textwrap

import pytest

pytest.importorskip("mjlab")

from mjlab.tasks.tracking.mdp.commands import MotionCommand  # noqa: E402

from omniclone.train.command import REPLACED_MOTION_COMMAND_STATE, MotionLibraryCommand  # noqa: E402

MJLAB = f"mjlab {importlib.metadata.version('mjlab')}"


def _class_ast(cls) -> ast.ClassDef:
    return ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0]


def _methods(cls) -> dict[str, ast.FunctionDef]:
    return {n.name: n for n in _class_ast(cls).body if isinstance(n, ast.FunctionDef)}


def _self_attrs(node: ast.AST, ctx: type) -> set[str]:
    """Attributes of `self` stored (ctx ast.Store) or read (ast.Load) anywhere in `node`."""
    return {n.attr for n in ast.walk(node)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "self" and isinstance(n.ctx, ctx)}


def _metrics_keys(node: ast.AST) -> set[str]:
    """Keys of `self.metrics[...] = ...` in `node`."""
    return {n.slice.value for n in ast.walk(node)
            if isinstance(n, ast.Subscript) and isinstance(n.ctx, ast.Store) and isinstance(n.slice, ast.Constant)
            and isinstance(n.value, ast.Attribute) and n.value.attr == "metrics"}


def _calls_to_self(node: ast.AST) -> set[str]:
    return {n.func.attr for n in ast.walk(node) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
            and isinstance(n.func.value, ast.Name) and n.func.value.id == "self"}


def _methods_we_never_run() -> set[str]:
    """mjlab's methods that run for none of our commands: overridden by ours, or called only from such methods."""
    parent, ours = _methods(MotionCommand), _methods(MotionLibraryCommand)
    dead = set(parent) & set(ours)
    our_calls = set().union(*(_calls_to_self(m) for m in ours.values()))
    changed = True
    while changed:
        changed = False
        for name, node in parent.items():
            if name in dead or name in our_calls or name.startswith("__"):
                continue
            callers = {c for c, m in parent.items() if name in _calls_to_self(m)}
            if callers and callers <= dead:
                dead.add(name)
                changed = True
    return dead


def test_motion_library_command_sets_what_mjlabs_motion_command_init_sets():
    parent_init, our_init = _methods(MotionCommand)["__init__"], _methods(MotionLibraryCommand)["__init__"]
    missing = _self_attrs(parent_init, ast.Store) - _self_attrs(our_init, ast.Store) - set(REPLACED_MOTION_COMMAND_STATE)
    assert not missing, (f"{MJLAB}: MotionCommand.__init__ sets {sorted(missing)}, which MotionLibraryCommand.__init__ "
                         "(omniclone/train/command.py, it skips the parent's __init__) does not: set them there, or list them "
                         "in REPLACED_MOTION_COMMAND_STATE with what replaces them")
    dead = _methods_we_never_run()
    metrics = _metrics_keys(parent_init) - _metrics_keys(our_init)
    for name, node in _methods(MotionCommand).items():
        if name not in dead and name != "__init__":
            written = _metrics_keys(node) & metrics
            assert not written, f"{MJLAB}: MotionCommand.{name} (which our command runs) writes metrics {sorted(written)} that our __init__ does not create"


def test_the_state_we_replace_is_read_only_by_mjlab_methods_we_never_run():
    dead = _methods_we_never_run()
    for name, node in _methods(MotionCommand).items():
        if name in dead or name == "__init__":
            continue
        used = _self_attrs(node, ast.Load) & set(REPLACED_MOTION_COMMAND_STATE)
        assert not used, (f"{MJLAB}: MotionCommand.{name} reads {sorted(used)}, state that MotionLibraryCommand replaces "
                          f"({', '.join(REPLACED_MOTION_COMMAND_STATE[a] for a in sorted(used))}) and does not set: override {name}")


def test_every_attribute_mjlabs_inherited_methods_read_is_set():
    """What the properties and viewer hooks we inherit read exists on our command: set in our __init__, by CommandTerm,
    by mjlab's own methods outside __init__ (lazily), or as a class attribute, property or method."""
    dead = _methods_we_never_run()
    parent = _methods(MotionCommand)
    provided = _self_attrs(_methods(MotionLibraryCommand)["__init__"], ast.Store) | set(dir(MotionLibraryCommand))
    provided |= set().union(*(_self_attrs(_class_ast(base), ast.Store) for base in MotionCommand.__mro__[1:-1]))  # CommandTerm, ManagerTermBase
    provided |= set().union(*(_self_attrs(m, ast.Store) for n, m in parent.items() if n != "__init__"))
    for name, node in parent.items():
        if name in dead or name == "__init__":
            continue
        unset = _self_attrs(node, ast.Load) - provided
        assert not unset, f"{MJLAB}: MotionCommand.{name} (which our command runs) reads self.{sorted(unset)}, which MotionLibraryCommand never sets"
