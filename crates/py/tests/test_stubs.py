"""The type stubs describe the native module exactly: every public name and member, nothing more."""

from __future__ import annotations

import ast
from pathlib import Path

import bedding
from bedding import _native


def _stub() -> ast.Module:
    return ast.parse((Path(bedding.__file__).parent / "_native.pyi").read_text())


def _public(names) -> set[str]:
    return {n for n in names if not n.startswith("_") or n == "__version__"}


def test_the_stub_names_every_public_native_name():
    stub = _stub()
    names = set()
    for node in stub.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    assert names == _public(dir(_native))


def test_the_stub_names_every_member_of_every_class():
    for node in _stub().body:
        if isinstance(node, ast.ClassDef):
            members = {m.name for m in node.body if isinstance(m, ast.FunctionDef) and m.name != "__init__"}
            actual = _public(vars(getattr(_native, node.name)))
            assert members == actual, node.name


def test_the_package_ships_py_typed():
    assert (Path(bedding.__file__).parent / "py.typed").is_file()
