"""The shape of the package: a generic core that knows no joint or muscle name, the paper's arm as
one model package beside it, and a package map (docs/architecture.md) that lists every module.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import limbsim

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "limbsim"
# The engine: statics, force sharing, muscle curves, solve, and any-model discovery. (The paper
# arm's own renderer, batch table layout and command line sit outside it.)
CORE = ("loading.py", "statics.py", "mechanics.py", "statics_model.py", "fast.py", "sharing.py", "solve.py",
        "musculoskeletal.py", "musculoskeletal_statics.py", "mujoco_muscle.py", "closed_loop.py",
        "musculoskeletal_solve.py", "arrays.py")


def _code_strings(path: Path) -> set[str]:
    """String constants of a module that are not docstrings."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    return {node.value for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in docstrings}


@pytest.mark.parametrize("module", CORE)
def test_the_core_knows_no_joint_or_muscle_name(module: str) -> None:
    model = limbsim.load_model()
    names = set(model.joint_names) | set(model.muscle_names)
    found = _code_strings(PACKAGE / module) & names
    assert not found, f"{module} names {sorted(found)}: the model (its MJCF) should say these"


def test_the_paper_arm_is_one_package_beside_the_core() -> None:
    paper_arm = {p.name for p in (PACKAGE / "paper_arm").glob("*.py")}
    assert {"model.py", "mjcf_writer.py", "hill.py", "paper.py", "reproduce.py"} <= paper_arm
    assert not (set(CORE) & paper_arm)
    assert (PACKAGE / "paper_arm" / "data" / "muscles.csv").is_file()


def test_the_readme_maps_every_module_once() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")  # the README's map
    block = text.split("# Package map", 1)[1].split("```", 2)[1]
    listed = re.findall(r"([A-Za-z_][A-Za-z0-9_]*\.py)", block)
    modules = sorted(p.name for p in PACKAGE.glob("*.py")) + sorted(
        p.name for sub in PACKAGE.iterdir() if sub.is_dir() and (sub / "__init__.py").is_file()
        for p in sub.glob("*.py") if p.name != "__init__.py")
    for sub in PACKAGE.iterdir():
        if sub.is_dir() and (sub / "__init__.py").is_file():
            assert f"{sub.name}/" in block, f"the subpackage {sub.name}/ is missing from the map"
    for name in modules:
        assert name in listed, f"{name} is missing from the README's package map"
    assert sorted(set(listed)) == sorted(set(modules)), "the map lists a module that does not exist"


def test_one_public_entry_per_concept() -> None:
    public = set(limbsim.__all__)
    assert {"StaticsEngine", "compute_statics", "Statics", "ForceSharingProblem", "PostureSolver"} <= public
    # the engines' inner paths are not entries of their own
    assert not ({"StaticsSolver", "FastStatics", "BatchStatics", "statics_batch", "FastSharing",
                 "MusculoskeletalStatics"} & public)
    assert not hasattr(limbsim.PostureSolver, "solve_many")


def test_exit_codes_are_defined_once() -> None:
    """Every module takes its exit codes from limbsim.exit_codes; none writes a number for one."""
    import limbsim.exit_codes as codes

    defined = re.compile(r"^\s*_?EXIT_[A-Z_]+\s*(?:,\s*_?EXIT_[A-Z_]+\s*)*=\s*[-\d(]", re.M)
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name != "exit_codes.py":
            assert not defined.search(path.read_text(encoding="utf-8")), (
                f"{path.relative_to(PACKAGE)} defines an exit code: import it from "
                f"limbsim.exit_codes")
    assert (codes.EXIT_OK, codes.EXIT_BAD_INPUT, codes.EXIT_CANNOT_HOLD, codes.EXIT_ENVIRONMENT,
            codes.EXIT_SOLVER_FAILED, codes.EXIT_INTERRUPTED, codes.EXIT_TERMINATED) == (
        0, 1, 2, 3, 4, 130, 143)


# The one import cycle left, owned by another change (the solve/sharing/fast split): every cycle
# found must lie inside it, so that it may shrink but nothing may join it and no new one appear.
KNOWN_CYCLE = frozenset({"limbsim", "limbsim.solve", "limbsim.sharing", "limbsim.fast",
                         "limbsim.executors", "limbsim.musculoskeletal_solve", "limbsim.statics",
                         "limbsim.polish"})


def _module_names() -> dict[str, Path]:
    """Dotted name -> file of every module of limbsim (a package by its ``__init__.py``)."""
    names = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules of limbsim that ``name`` imports anywhere in its file (at the top, inside
    functions, under TYPE_CHECKING): ``import x`` and ``from x import y`` (x, and x.y where it
    is a module), relative imports resolved."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            found |= {base} | {f"{base}.{a.name}" for a in node.names}
    return {m for m in found if m in modules and m != name}


def _import_graph() -> dict[str, set[str]]:
    """Module -> the modules it imports; a package importing its own submodules is no edge (the
    submodules do not need the package's ``__init__`` to be complete)."""
    modules = _module_names()
    return {name: {m for m in _imports(name, path, modules) if not m.startswith(name + ".")}
            for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(component)
    return found


def test_the_cycle_finder_finds_a_cycle_and_ignores_a_package_importing_its_own_modules() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [{"a", "b", "c"}]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    graph = _import_graph()
    assert "limbsim.render" in graph["limbsim.cli"]  # imported inside a function
    assert "limbsim.capability" in graph["limbsim.capability.polytope"]  # from ... import lp_hull
    assert "limbsim.capability.polytope" not in graph["limbsim.capability"]  # its own module


def test_nothing_outside_the_command_line_imports_it() -> None:
    """limbsim.cli sits on top: no library module imports it or any of its modules."""
    offenders = {name: sorted(m for m in imported if m == "limbsim.cli"
                              or m.startswith("limbsim.cli."))
                 for name, imported in _import_graph().items()
                 if name != "limbsim.cli" and not name.startswith("limbsim.cli.")}
    offenders = {name: found for name, found in offenders.items() if found}
    assert not offenders, f"library modules import the command line: {offenders}"


def test_imports_flow_one_way() -> None:
    """No import cycle among limbsim's modules, but for the one known cycle (which may shrink)."""
    new = [sorted(c) for c in _cycles(_import_graph()) if not c <= KNOWN_CYCLE]
    assert not new, f"import cycles: {new}"
