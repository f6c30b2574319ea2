"""The type stubs name what the extension module has: every public function and
class of _native is in _native.pyi and the reverse (a stub that drifts fails here)."""

import ast
from pathlib import Path

import geared_rotor_monitor._native as native

STUB = Path(__file__).resolve().parents[1] / "pysrc/geared_rotor_monitor/_native.pyi"


def test_stub_names_equal_the_module():
    tree = ast.parse(STUB.read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {t.target.id for t in tree.body if isinstance(t, ast.AnnAssign)}
    actual = {n for n in dir(native) if not n.startswith("_") or n in ("__version__", "__build_profile__")}
    assert stubbed == actual, (stubbed ^ actual)


def test_stub_signatures_name_the_real_parameters():
    tree = ast.parse(STUB.read_text())
    for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
        real = getattr(native, fn.name).__text_signature__  # "(model, speed_rpm, ...)"
        names = [a.arg for a in fn.args.args]
        real_names = [p.split("=")[0].strip() for p in real.strip("()").split(",") if p.strip()]
        assert names == real_names, (fn.name, names, real_names)
