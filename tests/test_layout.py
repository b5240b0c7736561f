"""The package's layout carries its design: data flows one way through the pipeline's stages
(a module imports only from its own stage or earlier ones), no module imports another's private
names, there are no import cycles, and no module grows past ~600 lines."""
import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "kanegen"

# the pipeline's stages, in order: a module may import from its stage and the ones before
STAGES = [
    ("kanegen.errors", "kanegen.version", "kanegen.progress", "kanegen.atomic"),
    ("kanegen.model", "kanegen.models"),            # descriptions; the bundled model files
    ("kanegen.derive",),
    ("kanegen.codegen",),
    ("kanegen.build",),
    ("kanegen.runtime", "kanegen.kernel_wrapper", "kanegen.loader", "kanegen.inputs",
     "kanegen.linear", "kanegen.blas", "kanegen.joint_laws"),
    ("kanegen.simulation", "kanegen.integrators"),
    ("kanegen.analysis", "kanegen.models.beams"),   # beam builders apply supports to the
    ("kanegen.measure",),                           # linear model
    ("kanegen.cli", "kanegen.__main__", "kanegen"),
]
MAX_LINES = 600


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_package else parts)
        yield name, is_package, path


def _stage(module: str) -> int:
    best, rank = -1, None
    for k, prefixes in enumerate(STAGES):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, rank = len(p), k
    return rank


def _imports(name, is_package, path):
    """(target module, imported names, line, at module level) of every kanegen import."""
    tree = ast.parse(path.read_text())
    package = name.split(".") if is_package else name.split(".")[:-1]
    top = {id(n) for n in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "kanegen" or target.startswith("kanegen."):
                yield target, [a.name for a in node.names], node.lineno, id(node) in top
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("kanegen"):
                    yield a.name, [], node.lineno, id(node) in top


MODULES = list(_modules())


def test_data_flows_one_way():
    back = []
    for name, is_package, path in MODULES:
        own = _stage(name)
        for target, names, line, _ in _imports(name, is_package, path):
            for full in [f"{target}.{n}" for n in names] + [target]:
                if full.startswith("kanegen.generated"):
                    break
                if _stage(full) is not None:
                    if _stage(full) > own and not (is_package and full.startswith(name)):
                        back.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports "
                                    f"{full} (a later stage)")
                    break
    assert not back, "\n".join(back)


def test_no_private_names_cross_modules():
    private = [f"{path.relative_to(PACKAGE.parent)}:{line} imports {n} from {target}"
               for name, is_package, path in MODULES
               for target, names, line, _ in _imports(name, is_package, path)
               for n in names if n.startswith("_") and n != "__version__"]
    assert not private, "\n".join(private)


def test_no_import_cycles():
    """Module-level imports between kanegen modules form no cycle."""
    known = {name for name, _, _ in MODULES}
    graph = {}
    for name, is_package, path in MODULES:
        edges = set()
        for target, names, _, at_top in _imports(name, is_package, path):
            if not at_top:
                continue
            for n in names:
                if f"{target}.{n}" in known:
                    edges.add(f"{target}.{n}")
            if target in known and target != name:
                edges.add(target)
        graph[name] = edges
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            # a package importing its own submodules is how it re-exports them
            if nxt.startswith(node + "."):
                continue
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"
    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


# private attributes reached from outside their object: SymPy's documented time symbol, a
# generated package's extension module (named _kernels), a classmethod building its instance
OUTSIDE_PRIVATE_OK = {"me.dynamicsymbols._t", "mod._kernels", "model._data"}


def test_no_private_attributes_of_other_objects():
    """``obj._name`` only on self, cls or super(): no module reaches into another's insides."""
    found = []
    for _, _, path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                continue
            base = node.value
            if isinstance(base, ast.Name) and base.id in ("self", "cls"):
                continue
            if isinstance(base, ast.Call) and ast.unparse(base.func) == "super":
                continue
            if ast.unparse(node) not in OUTSIDE_PRIVATE_OK:
                found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno} "
                             f"{ast.unparse(node)}")
    assert not found, "\n".join(found)


def test_modules_stay_small():
    big = [f"{path.relative_to(PACKAGE.parent)}: {n} lines"
           for _, _, path in MODULES if (n := len(path.read_text().splitlines())) > MAX_LINES]
    assert not big, "\n".join(big)


def test_every_module_has_a_docstring():
    missing = [str(path.relative_to(PACKAGE.parent)) for _, _, path in MODULES
               if ast.get_docstring(ast.parse(path.read_text())) is None]
    assert not missing, "\n".join(missing)
