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


# --------------------------------------------------------------------------- the import graph

def _module_names() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its own name)."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = path
    return modules


def _import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports: every ``import`` and ``from`` statement,
    at module level, inside functions and under ``if TYPE_CHECKING`` alike (``from a import b``
    imports both ``a`` and, when it is a module, ``a.b``)."""
    modules = _module_names()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(anchor + ([node.module] if node.module else []))
                targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
            else:
                continue
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


# The paper arm's own front ends, being moved into limbsim/cli/ (issue #21) by another change;
# until then they still import limbsim.paper_arm. Nothing else may.
_PAPER_ARM_FRONT_ENDS_BEING_MOVED = {"limbsim.batch", "limbsim.render", "limbsim.sagittal_camera"}


def _may_import_the_paper_arm(module: str) -> bool:
    return (module == "limbsim" or module.startswith("limbsim.paper_arm")
            or module.startswith("limbsim.cli") or module in _PAPER_ARM_FRONT_ENDS_BEING_MOVED)


def test_the_graph_sees_every_kind_of_import() -> None:
    """The checks below read a real graph: lazy, relative and package imports are edges."""
    graph = _import_graph()
    assert "limbsim.paper_arm.model" in graph["limbsim.paper_arm"]  # from ... import model
    assert "limbsim.paper_arm.model" in graph["limbsim.paper_arm.curves"]  # under TYPE_CHECKING
    assert "limbsim.musculoskeletal" in graph["limbsim.loading"]  # inside a function
    assert "limbsim.mujoco_import" in graph["limbsim.mechanics"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_core_module_imports_the_paper_arm() -> None:
    """The paper's arm is a model package on top of the core: the core finds it by name
    (limbsim.model_registry), never by import. Only the package itself, the public façade
    (limbsim/__init__.py, which imports it so that it registers) and the CLI import it."""
    graph = _import_graph()
    offenders = {m: sorted(t for t in targets if t.startswith("limbsim.paper_arm"))
                 for m, targets in graph.items() if not _may_import_the_paper_arm(m)}
    offenders = {m: t for m, t in offenders.items() if t}
    assert not offenders, f"core modules import the paper arm: {offenders}"
    assert "limbsim.paper_arm" in graph["limbsim"]


def _outside_the_cycle_check(module: str) -> bool:
    """The command line, the batch and the renderers (whose own cycle another change is breaking,
    issue #21) and the paper arm's package, which is not core."""
    return (module.startswith(("limbsim.cli", "limbsim.batch", "limbsim.render", "limbsim.paper_arm"))
            or module in {"limbsim.image_annotations", "limbsim.sagittal_camera"})


def test_the_core_has_no_import_cycle() -> None:
    graph = _import_graph()
    core = {m: {t for t in targets if not _outside_the_cycle_check(t)}
            for m, targets in graph.items() if not _outside_the_cycle_check(m)}
    assert "limbsim.solve" in core and "limbsim.sharing" in core
    assert _cycles(core) == [], "import cycles among core modules"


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

    from limbsim import model_registry
    from limbsim.loading import load_generic_model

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
    from limbsim.musculoskeletal import MusculoskeletalModel

    model = limbsim.load_model("Tiny_Test_Arm", balanced=["hinge"])
    assert isinstance(model, MusculoskeletalModel)
    assert model.coordinate_names == ("hinge",) and model.muscle_names == ("flexor",)
    assert tiny_source == [{"locked": (), "balanced": ["hinge"], "sites": ()}]
    with pytest.raises(ValueError, match="belong to the paper's arm"):
        limbsim.load_model("tiny_test_arm", centre_of_mass="reference")
    with pytest.raises(ValueError, match="did you mean the MuJoCo model 'tiny_test_arm'"):
        limbsim.load_model("tiny_test_ar")
    # the defaults are as they were
    assert limbsim.load_model().variant is limbsim.Variant.ANATOMICAL
    assert limbsim.load_model(limbsim.Variant.PAPER).variant is limbsim.Variant.PAPER


def test_an_unregistered_model_source_is_an_unknown_name(tiny_source) -> None:
    from limbsim import model_registry

    model_registry.unregister_model("tiny_test_arm")
    with pytest.raises(ValueError, match=r"Unknown model variant 'tiny_test_arm'; choose one of "
                                         r"anatomical, paper\.$"):
        limbsim.load_model("tiny_test_arm")


def test_registered_muscle_curves_are_found_by_name() -> None:
    """PostureSolver(curves=name) builds what the registry holds under the name."""
    from limbsim import model_registry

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
    from limbsim import model_registry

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
