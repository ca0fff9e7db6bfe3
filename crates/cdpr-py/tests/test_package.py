"""The package surface: __all__, the stubs and py.typed agree with the native module."""

import ast
import inspect
import pathlib

import pytest

import cdpr
from cdpr import _core

PACKAGE = pathlib.Path(cdpr.__file__).parent


def test_all_names_exist_and_the_native_module_is_private():
    for name in cdpr.__all__:
        assert hasattr(cdpr, name), name
    assert "_core" not in cdpr.__all__
    assert cdpr.__version__ == _core.__version__
    assert (PACKAGE / "py.typed").exists()


def stub_tree():
    return ast.parse((PACKAGE / "_core.pyi").read_text())


def test_stubs_name_every_public_native_item():
    tree = stub_tree()
    top = set()
    classes = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            classes[node.name] = {
                n.name if isinstance(n, (ast.FunctionDef,)) else n.target.id
                for n in node.body
                if isinstance(n, ast.FunctionDef) or (isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name))
            }
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            top.add(node.target.id)
    runtime = {n for n in dir(_core) if not n.startswith("_")} | {"__version__"}
    assert runtime <= top, runtime - top
    for name, members in classes.items():
        cls = getattr(_core, name, None)
        if cls is None or issubclass(cls, BaseException):
            continue
        public = {n for n in dir(cls) if not n.startswith("_")}
        assert public == members - {n for n in members if n.startswith("_")}, (name, public ^ members)


def test_public_items_have_docstrings():
    for name in cdpr.__all__:
        obj = getattr(cdpr, name)
        if inspect.isclass(obj) or inspect.isroutine(obj):
            assert obj.__doc__, name
    for name, member in inspect.getmembers(cdpr.Robot):
        if not name.startswith("_"):
            assert member.__doc__ if not isinstance(member, property) else True, name


def test_stubtest_finds_the_stubs_consistent():
    # mypy's stubtest compares every signature of the stub with the runtime module.
    from mypy import stubtest  # scripts/test-python.sh installs mypy, so this never skips
    assert stubtest.test_stubs(stubtest.parse_options(["cdpr._core"])) == 0
