"""The shipped type stubs cover the native module: every public name, every Material method."""

import ast
import pathlib

import lobes
from lobes import _lobes

STUB = pathlib.Path(lobes.__file__).with_name("_lobes.pyi")


def test_the_stubs_name_every_public_function_and_method():
    tree = ast.parse(STUB.read_text())
    top = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    top |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    public = {n for n in dir(_lobes) if not n.startswith("_")} | {"__version__"}
    assert public <= top, public - top
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Material")
    methods = {n.name for n in cls.body if isinstance(n, ast.FunctionDef)}
    assert {n for n in dir(lobes.Material) if not n.startswith("_")} <= methods
    assert (STUB.parent / "py.typed").exists()


def test_the_version_is_the_workspace_version():
    cargo = (pathlib.Path(__file__).resolve().parents[3] / "Cargo.toml").read_text()
    assert f'version = "{lobes.__version__}"' in cargo
