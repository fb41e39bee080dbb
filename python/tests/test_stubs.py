"""python/collisense/_native.pyi covers the extension: every public name, every method and
property, with the runtime's parameter names and defaults, and a one-line docstring each.
A plain ast check (no mypy needed)."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

cs = pytest.importorskip("collisense")
native = cs._native

PKG = Path(__file__).resolve().parents[1] / "collisense"
STUB = PKG / "_native.pyi"


@pytest.fixture(scope="module")
def tree() -> ast.Module:
    return ast.parse(STUB.read_text(encoding="utf-8"), filename=str(STUB))


def top_level(tree: ast.Module) -> dict:
    out = {}
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Name):
                    out[t.id] = node
    return out


def members(cls: ast.ClassDef) -> dict:
    return {n.name: n for n in cls.body if isinstance(n, ast.FunctionDef)}


def decorators(fn: ast.FunctionDef) -> set:
    return {d.id for d in fn.decorator_list if isinstance(d, ast.Name)}


def stub_params(fn: ast.FunctionDef, drop_self: bool) -> list:
    """[(name, has_default, default_literal)] of a stub function."""
    a = fn.args
    pos = a.posonlyargs + a.args
    defaults = [None] * (len(pos) - len(a.defaults)) + list(a.defaults)
    out = []
    for arg, d in zip(pos, defaults):
        out.append((arg.arg, d is not None, _literal(d)))
    for arg, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((arg.arg, d is not None, _literal(d)))
    if drop_self and out and out[0][0] in ("self", "cls"):
        out = out[1:]
    return out


def _literal(node):
    if node is None:
        return None
    try:
        return ast.literal_eval(node)
    except ValueError:
        return Ellipsis


def runtime_params(obj) -> list | None:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        has = p.default is not inspect.Parameter.empty
        out.append((p.name, has, p.default if has else None))
    return out


def same_params(stub, runtime) -> bool:
    if [(n, h) for n, h, _ in stub] != [(n, h) for n, h, _ in runtime]:
        return False
    # defaults given as literals in the stub must equal the runtime's ('...' is accepted)
    return all(s is Ellipsis or s == r for (_, h, s), (_, _, r) in zip(stub, runtime) if h)


def one_line_doc(node) -> bool:
    doc = ast.get_docstring(node)
    return bool(doc) and "\n" not in doc.strip()


def public_runtime_names() -> set:
    return {n for n in dir(native) if not n.startswith("_")} | {"__version__"}


def test_stub_file_exists_and_parses(tree):
    assert STUB.is_file()
    assert (PKG / "py.typed").is_file()
    assert isinstance(tree, ast.Module)


def test_every_public_name_of_the_package_is_in_the_stub(tree):
    names = top_level(tree)
    # the pure-Python helpers (collisense.recording) carry their annotations in their source
    python_names = [n for n in cs.__all__ if getattr(getattr(cs, n), "__module__", "") == "collisense.recording"]
    assert sorted(python_names) == ["plot_recording", "replay", "select_joints"]
    native_names = [n for n in cs.__all__ if n not in python_names]
    missing = [n for n in native_names if n not in names]
    assert not missing, f"not in {STUB.name}: {missing}"


def test_every_name_of_the_extension_is_in_the_stub(tree):
    names = top_level(tree)
    missing = sorted(n for n in public_runtime_names() if n not in names)
    assert not missing, missing
    # and the stub declares nothing public that does not exist
    extra = sorted(n for n in names if not n.startswith("_") and not hasattr(native, n))
    assert not extra, extra


def test_function_signatures_match_the_runtime(tree):
    names = top_level(tree)
    checked = 0
    for name in sorted(public_runtime_names()):
        obj = getattr(native, name)
        if inspect.isclass(obj) or not callable(obj):
            continue
        node = names[name]
        assert isinstance(node, ast.FunctionDef), name
        rt = runtime_params(obj)
        assert rt is not None, name
        st = stub_params(node, drop_self=False)
        assert same_params(st, rt), (name, st, rt)
        assert node.returns is not None, f"{name}: no return annotation"
        assert one_line_doc(node), f"{name}: needs a one-line docstring"
        checked += 1
    assert checked >= 12


def runtime_members(cls) -> dict:
    out = {}
    for attr, value in vars(cls).items():
        if attr.startswith("_") and attr != "__len__":
            continue
        out[attr] = value
    return out


def test_class_members_match_the_runtime(tree):
    names = top_level(tree)
    classes = [n for n in sorted(public_runtime_names()) if inspect.isclass(getattr(native, n))]
    assert len(classes) >= 14
    for name in classes:
        cls = getattr(native, name)
        node = names[name]
        assert isinstance(node, ast.ClassDef), name
        assert one_line_doc(node), f"{name}: needs a one-line docstring"
        if issubclass(cls, BaseException):
            continue
        stub = members(node)
        rt = runtime_members(cls)
        missing = sorted(set(rt) - set(stub))
        extra = sorted(a for a in set(stub) - set(rt) if not a.startswith("__") or a == "__len__")
        assert not missing, f"{name}: stub lacks {missing}"
        assert not extra, f"{name}: stub declares {extra}, which the runtime class does not have"
        for attr, value in rt.items():
            fn = stub[attr]
            assert one_line_doc(fn), f"{name}.{attr}: needs a one-line docstring"
            assert fn.returns is not None, f"{name}.{attr}: no return annotation"
            if inspect.isgetsetdescriptor(value) or isinstance(value, property):
                assert "property" in decorators(fn), f"{name}.{attr} is a property at runtime"
                continue
            assert "property" not in decorators(fn), f"{name}.{attr} is a method at runtime"
            is_static = isinstance(value, staticmethod)
            assert is_static == ("staticmethod" in decorators(fn)), f"{name}.{attr}: staticmethod mismatch"
            st = stub_params(fn, drop_self=not is_static)
            rtp = runtime_params(getattr(cls, attr))
            if rtp is None:
                continue
            assert same_params(st, rtp), (f"{name}.{attr}", st, rtp)
        # the constructor
        ctor = runtime_params(cls)
        if ctor is not None:
            assert "__init__" in stub, f"{name}: stub lacks __init__"
            st = stub_params(stub["__init__"], drop_self=True)
            assert same_params(st, ctor), (f"{name}.__init__", st, ctor)
            assert one_line_doc(stub["__init__"])
        else:
            assert "__init__" not in stub, f"{name} cannot be constructed from Python"


def test_stub_uses_numpy_typing(tree):
    text = STUB.read_text(encoding="utf-8")
    assert "from numpy.typing import" in text and "NDArray[np.float64]" in text
