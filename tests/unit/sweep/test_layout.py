"""The sweep package's import order: each module imports only those before it in
ORDER, the package's own modules at module level; inside functions only the heavy
third-party modules load (late)."""

import ast
from pathlib import Path

import hmadem.sweep

PACKAGE = Path(hmadem.sweep.__file__).parent
ORDER = ["values", "spec", "store", "point", "worker", "execute", "refit"]
#: what may be imported inside a function: heavy third-party modules
LATE = {"pandas", "tqdm", "dask", "lammps", "matplotlib"}


def imports(tree):
    """(relative module, level, inside a function) of every import statement."""
    out = []

    def walk(node, in_func):
        for child in ast.iter_child_nodes(node):
            f = in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.ImportFrom):
                out.append((child.module or "", child.level, f))
            elif isinstance(child, ast.Import):
                out.extend((a.name, 0, f) for a in child.names)
            walk(child, f)

    walk(tree, False)
    return out


def test_every_module_is_in_the_order_and_has_all():
    names = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__")
    assert names == sorted(ORDER)
    for name in ORDER:
        mod = __import__(f"hmadem.sweep.{name}", fromlist=["__all__"])
        assert mod.__all__ and all(hasattr(mod, n) for n in mod.__all__), name


def test_modules_import_only_earlier_ones_and_only_heavy_modules_late():
    for name in ORDER:
        for module, level, in_func in imports(ast.parse((PACKAGE / f"{name}.py").read_text())):
            if level == 1:  # hmadem.sweep.<module>
                own = module.split(".")[0]
                assert ORDER.index(own) < ORDER.index(name), f"{name} imports .{own}"
            if in_func:
                assert level == 0 and module.split(".")[0] in LATE, \
                    f"{name} imports {'.' * level}{module} inside a function"
