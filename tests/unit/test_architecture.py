"""The package's shape, checked: the import contract (layers, no cycles) and the size
limits of issue 13 (no function over 100 lines, no module over 700 lines in src/)."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "hmadem"
MAX_FUNCTION_LINES = 100
MAX_MODULE_LINES = 700


def _lint_imports() -> list[str]:
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.fail("lint-imports is not installed: pip install -e '.[test]'")
    return [exe, "--config", str(ROOT / "pyproject.toml"), "--no-cache"]


def test_the_import_contract_is_kept():
    """Layers (apps > sweep > post > protocols > lmp > assembly > image > library), no
    cycles inside any package, independent subcommands: see [tool.importlinter]."""
    proc = subprocess.run(_lint_imports(), cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_the_contract_names_real_modules_and_catches_an_upward_import(tmp_path):
    """The check can fail: a copy of the package with one upward import (the library's
    units importing the CLI) breaks the layers contract."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = next(c for c in config["contracts"] if c["type"] == "layers")["layers"]
    names = {n.strip(" ()") for layer in layers for n in layer.replace("|", ":").split(":")}
    optional = {n.strip(" ()") for layer in layers for n in layer.replace("|", ":").split(":")
                if n.strip().startswith("(")}
    for name in sorted(names - optional):
        rel = Path(*name.split(".")[1:])
        assert (SRC / f"{rel}.py").exists() or (SRC / rel / "__init__.py").exists(), name
    pkg = tmp_path / "hmadem"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so", "data"))
    with open(pkg / "units.py", "a") as fh:
        fh.write("\nfrom . import cli  # an upward import\n")
    (tmp_path / "pyproject.toml").write_text(
        "[tool.importlinter]\nroot_package = 'hmadem'\n[[tool.importlinter.contracts]]\n"
        "name = 'layers'\ntype = 'layers'\nlayers = ["
        + ", ".join(repr(layer) for layer in layers) + "]\n")
    cmd = _lint_imports()
    cmd[2] = str(tmp_path / "pyproject.toml")
    env = {"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env=env)
    assert proc.returncode != 0
    assert "hmadem.units -> hmadem.cli" in proc.stdout


def _functions(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def size_violations(src: Path = SRC) -> list[str]:
    """``path:line name is N lines`` for every function over MAX_FUNCTION_LINES lines
    (decorators and docstring included) and every module over MAX_MODULE_LINES lines."""
    out = []
    for path in sorted(src.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(src.parent)
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES:
            out.append(f"{rel}: module is {n} lines")
        for fn in _functions(ast.parse(text, filename=str(path))):
            start = min([fn.lineno] + [d.lineno for d in fn.decorator_list])
            length = fn.end_lineno - start + 1
            if length > MAX_FUNCTION_LINES:
                out.append(f"{rel}:{fn.lineno} {fn.name}() is {length} lines")
    return out


def test_size_check_counts_functions_and_modules(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    (tmp_path / "big.py").write_text(f"def small():\n    return 1\n\n\ndef big():\n{body}\n")
    (tmp_path / "long.py").write_text("x = 1\n" * (MAX_MODULE_LINES + 1))
    (tmp_path / "ok.py").write_text("x = 1\n" * MAX_MODULE_LINES)
    assert size_violations(tmp_path) == [f"{tmp_path.name}/big.py:5 big() is 101 lines",
                                         f"{tmp_path.name}/long.py: module is 701 lines"]


def test_no_function_over_100_lines_and_no_module_over_700_lines():
    found = size_violations()
    assert not found, "\n".join(found)


def test_every_test_data_file_is_named_in_datafiles():
    """tests/datafiles.py names every file under tests/data (directly or by the run
    folder that holds it), and every name it gives exists."""
    import datafiles

    named = {v for k, v in vars(datafiles).items() if k.isupper() and isinstance(v, Path)}
    for path in named:
        assert path.exists(), path
    # run folders named as a whole (tiny_run, driver_run), not a category (data/image)
    folders = {p for p in named if p.is_dir() and datafiles.DATA in p.parents
               and p.parent != datafiles.DATA}
    for f in sorted(datafiles.DATA.rglob("*")):
        if f.is_dir() or f.name == "README.md" or "__pycache__" in f.parts:
            continue
        assert f in named or any(d in f.parents for d in folders), \
            f"{f.relative_to(datafiles.DATA)} is not named in tests/datafiles.py"
