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
CORE = ("model/loading.py", "model/musculoskeletal.py", "arrays.py", "muscles/mujoco_muscle.py",
        *(f"{package}/{p.name}" for package in ("statics", "sharing", "solve")
          for p in sorted((PACKAGE / package).glob("*.py"))))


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
    paper_arm = {p.name for p in (PACKAGE / "models" / "paper_arm").glob("*.py")}
    assert {"model.py", "mjcf_writer.py", "hill.py", "paper.py", "reproduce.py"} <= paper_arm
    assert not any(module.startswith("models/") for module in CORE)
    assert (PACKAGE / "models" / "paper_arm" / "data" / "muscles.csv").is_file()


def _mapped_paths(block: str) -> tuple[set[str], set[str]]:
    """The modules and packages a package map lists, as paths under limbsim/: a line's indent
    (two spaces a level) places it in the package above it; ``a.py, b.py`` lists two."""
    modules, packages, stack = set(), set(), []
    for line in block.strip("\n").splitlines()[1:]:  # the first line is limbsim/ itself
        depth = (len(line) - len(line.lstrip(" "))) // 2 - 1
        names = re.match(r"((?:[A-Za-z_][A-Za-z0-9_]*(?:\.py|/)(?:, )?)+)", line.lstrip(" "))
        assert names, f"the map's line {line!r} names no module or package"
        del stack[depth:]
        for name in names.group(1).split(", "):
            if name.endswith("/"):
                stack.append(name.rstrip("/"))
                packages.add("/".join(stack))
            else:
                modules.add("/".join([*stack, name]))
    return modules, packages


def test_the_package_map_reader_places_lines_by_indent() -> None:
    block = "\nlimbsim/\n  a.py  x\n  p/  y\n    b.py, c.py  z\n    q/\n      d.py\n  e.py\n"
    assert _mapped_paths(block) == ({"a.py", "p/b.py", "p/c.py", "p/q/d.py", "e.py"}, {"p", "p/q"})


def test_the_readme_maps_every_module_once() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")  # the README's map
    block = text.split("# Package map", 1)[1].split("```", 2)[1]
    listed, packages = _mapped_paths(block)
    tree = {p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py")
            if "__pycache__" not in p.parts}
    tree_packages = {p.parent.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("__init__.py")
                     if p.parent != PACKAGE}
    assert tree_packages - packages == set(), "subpackages missing from the map"
    missing = {m for m in tree if not m.endswith("__init__.py")} - listed
    assert not missing, f"modules missing from the package map: {sorted(missing)}"
    assert listed - tree == set(), "the map lists a module that does not exist"
    assert packages - tree_packages == set(), "the map lists a package that does not exist"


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


# --------------------------------------------------------------------------- the import graph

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
    """No import cycle among limbsim's modules (a package importing its own modules is none)."""
    found = [sorted(c) for c in _cycles(_import_graph())]
    assert not found, f"import cycles: {found}"


def _may_import_the_paper_arm(module: str) -> bool:
    return (module == "limbsim" or module.startswith("limbsim.models.paper_arm")
            or module == "limbsim.cli" or module.startswith("limbsim.cli."))


def test_the_graph_sees_every_kind_of_import() -> None:
    """The checks below read a real graph: lazy, relative and package imports are edges."""
    graph = _import_graph()
    assert "limbsim.model.model" in graph["limbsim.models.paper_arm.curves"]  # under TYPE_CHECKING
    assert "limbsim.model.musculoskeletal" in graph["limbsim.model.loading"]  # inside a function
    assert "limbsim.mujoco_import" in graph["limbsim.statics.mechanics"]
    modules = _module_names()
    assert "limbsim.models.paper_arm.model" in _imports("limbsim.models.paper_arm", modules["limbsim.models.paper_arm"],
                                                 modules)  # from . import model


def test_no_core_module_imports_the_paper_arm() -> None:
    """The paper's arm is a model package on top of the core: the core finds it by name
    (limbsim.model.registry), never by import. Only the package itself, the public façade
    (limbsim/__init__.py, which imports it so that it registers) and the CLI import it."""
    graph = _import_graph()
    offenders = {m: sorted(t for t in targets if t.startswith("limbsim.models.paper_arm"))
                 for m, targets in graph.items() if not _may_import_the_paper_arm(m)}
    offenders = {m: t for m, t in offenders.items() if t}
    assert not offenders, f"core modules import the paper arm: {offenders}"
    modules = _module_names()
    assert "limbsim.models.paper_arm" in _imports("limbsim", modules["limbsim"], modules)  # registers it


# --------------------------------------------------------------------------- the registry

TINY_MJCF = """
<mujoco model="tiny">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link"><joint name="hinge" type="hinge" axis="0 1 0" range="-1 1"/>
      <geom size="0.05" mass="1"/><site name="origin" pos="0.05 0 0"/>
      <site name="tip" pos="0.05 0 -0.2"/>
    </body>
  </worldbody>
  <tendon><spatial name="flexor"><site site="origin"/><site site="tip"/></spatial></tendon>
  <actuator><muscle name="flexor" tendon="flexor" force="100" lengthrange="0.1 0.6"/></actuator>
</mujoco>
"""


@pytest.fixture
def tiny_source():
    """A model source named ``tiny_test_arm``, registered for the test and forgotten after it."""
    import mujoco

    from limbsim.model import registry as model_registry
    from limbsim.model.loading import load_generic_model

    calls: list[dict] = []

    def load(**options):
        calls.append(options)
        return load_generic_model(mujoco.MjSpec.from_string(TINY_MJCF), **options)

    model_registry.register_model("tiny_test_arm", load, options=("locked", "balanced", "sites"))
    try:
        yield calls
    finally:
        model_registry.unregister_model("tiny_test_arm")


def test_a_registered_model_source_loads_by_name(tiny_source) -> None:
    from limbsim.model.model import Model
    from limbsim.models.paper_arm.model import arm_build

    model = limbsim.load_model("Tiny_Test_Arm", balanced=["hinge"])
    assert isinstance(model, Model)
    assert model.coordinate_names == ("hinge",) and model.muscle_names == ("flexor",)
    assert tiny_source == [{"locked": (), "balanced": ["hinge"], "sites": ()}]
    with pytest.raises(ValueError, match="belong to the paper's arm"):
        limbsim.load_model("tiny_test_arm", centre_of_mass="reference")
    with pytest.raises(ValueError, match="did you mean the MuJoCo model 'tiny_test_arm'"):
        limbsim.load_model("tiny_test_ar")
    # the defaults are as they were
    assert arm_build(limbsim.load_model()).variant is limbsim.Variant.ANATOMICAL
    assert arm_build(limbsim.load_model(limbsim.Variant.PAPER)).variant is limbsim.Variant.PAPER


def test_an_unregistered_model_source_is_an_unknown_name(tiny_source) -> None:
    from limbsim.model import registry as model_registry

    model_registry.unregister_model("tiny_test_arm")
    with pytest.raises(ValueError, match=r"Unknown model variant 'tiny_test_arm'; choose one of "
                                         r"anatomical, paper\.$"):
        limbsim.load_model("tiny_test_arm")


def test_registered_muscle_curves_are_found_by_name() -> None:
    """PostureSolver(curves=name) builds what the registry holds under the name."""
    from limbsim.model import registry as model_registry

    paper = model_registry.curve_provider("paper")
    built = []

    def build(model, parameters):
        curves = paper.build(model, None)
        built.append(curves)
        return curves

    model_registry.register_curves("tiny_test_curves", build)
    try:
        model = limbsim.load_model()
        solver = limbsim.PostureSolver(model, curves="TINY_TEST_CURVES")
        assert solver.curves == "tiny_test_curves" and len(built) == 1
        assert solver.hill_parameters is None  # these curves take no parameters
        with pytest.raises(ValueError, match="Unknown muscle curves 'nope'; choose one of paper, "
                                             "millard, mujoco, tiny_test_curves"):
            limbsim.PostureSolver(model, curves="nope")
    finally:
        model_registry.unregister_curves("tiny_test_curves")
    assert limbsim.PostureSolver(model).curves is limbsim.CurveChoice.PAPER


def test_a_registered_source_gets_its_own_options_only() -> None:
    from limbsim.model import registry as model_registry

    model_registry.register_model("tiny_test_scaled", lambda scale=1.0: ("scaled", scale),
                                  options=("scale",))
    try:
        assert limbsim.load_model("tiny_test_scaled", scale=3.0) == ("scaled", 3.0)
        with pytest.raises(ValueError, match=r"forearm belong to the paper's arm; "
                                             r"'tiny_test_scaled' takes scale\."):
            limbsim.load_model("tiny_test_scaled", forearm="neutral")
        with pytest.raises(ValueError, match="scale belong to another model; 'paper' takes "
                                             "centre_of_mass, forearm"):
            limbsim.load_model("paper", scale=2.0)
        with pytest.raises(ValueError, match="A model source named 'tiny_test_scaled' is "
                                             "registered already"):
            model_registry.register_model("tiny_test_scaled", lambda: None)
    finally:
        model_registry.unregister_model("tiny_test_scaled")
    with pytest.raises(TypeError, match="unexpected option.*scale"):
        limbsim.load_model(scale=2.0)


# --------------------------------------------------------------------------- one statics engine

# The engine's inner paths, and the modules that may take them directly instead of StaticsEngine:
# the engine itself and its package; the solver, whose fast backend stages the batched path's
# steps between its own (tested equal to the engine in tests/test_statics_paths.py); the paper
# arm's Monte Carlo, which runs the batched path on a perturbed statics-only model.
INNER_STATICS = {"StaticsSolver", "FastStatics", "musculoskeletal_statics"}
MAY_TAKE_INNER_STATICS = ("limbsim.statics.", "limbsim.solve.", "limbsim.studies.uncertainty.study")


def test_every_other_module_takes_its_statics_from_the_engine() -> None:
    offenders = {}
    for name, path in _module_names().items():
        if name.startswith(MAY_TAKE_INNER_STATICS):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                taken = {a.name for a in node.names} & INNER_STATICS
                if taken:
                    offenders.setdefault(name, set()).update(taken)
    assert not offenders, (f"modules bypass limbsim.statics.engine.StaticsEngine: {offenders}; "
                           f"use StaticsEngine(model).compute(postures, loads)")
