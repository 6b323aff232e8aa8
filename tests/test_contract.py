"""Contract over every registered robot and every shipped problem.

Each shipped problem loads, plans with its own method (few samples), and the solution is
found and ok; the crossing residual recomputed with numeric Pinocchio from the sampled
task motion is ~0; efforts are finite and agree with an independent recomputation; the
CSV has the documented columns and round-trips through read_csv.
"""

import numpy as np
import pytest

import crossing
import problems
import robots
from crossing.trajectory import csv_columns
from crossing.verify import verify_trajectory

SAMPLES = 41


@pytest.fixture(scope="module")
def planned():
    cache = {}

    def get(name):
        if name not in cache:
            p = crossing.load_problem(name, [f"plan.samples={SAMPLES}"])
            cache[name] = (p, crossing.build_mechanism(p), crossing.plan(p))
        return cache[name]

    return get


@pytest.mark.parametrize("robot", sorted(robots.REGISTRY))
def test_every_robot_has_a_shipped_problem_that_builds(robot):
    names = [n for n in problems.REGISTRY if crossing.load_problem(n).robot == robot]
    assert names, f"robot {robot!r} has no shipped problem (problems/*.toml)"
    mech = crossing.build_mechanism(crossing.load_problem(names[0]))
    assert mech.n_act == len(mech.actuator_names) > 0 and mech.nq == mech.nv


@pytest.mark.parametrize("name", sorted(problems.REGISTRY))
def test_shipped_problem_plans_and_reverifies(name, planned, tmp_path):
    p, mech, sol = planned(name)
    assert sol.found and sol.status == "ok", sol.message
    tr = sol.trajectory
    assert np.all(np.isfinite(tr.tau)) and np.all(np.isfinite(tr.q_full))
    # independent recomputation from the task motion only (numeric Pinocchio)
    ver = verify_trajectory(mech, tr)
    assert ver.crossing_residual is not None and ver.crossing_residual < 1e-9
    scale = float(np.max(np.abs(tr.tau)))
    assert abs(sol.crossing_residual) < 1e-9 * max(1.0, scale)
    assert ver.effort_rel_error < 1e-8 and ver.closure_residual < 1e-9
    # one crossing, at the planned instant
    assert sol.locus_times == pytest.approx([sol.crossing_time], abs=1e-9)
    # the CSV: documented columns, strictly increasing times, round trip
    out = tmp_path / f"{name}.csv"
    crossing.write_csv(tr, out)
    back = crossing.read_csv(out)
    m = mech.model  # ball joints from the Pinocchio model: their quaternions come last
    balls = [m.names[j] for j in range(1, m.njoints) if m.joints[j].nq == 4 and m.joints[j].nv == 3]
    quats = [f"q_{b}_{c}" for b in balls for c in ("qx", "qy", "qz", "qw")]
    assert list(back) == csv_columns(tr.task_names, tr.actuator_names, balls)
    assert list(back)[len(list(back)) - len(quats) :] == quats
    assert list(back)[:1] == ["t"]
    assert list(back)[len(list(back)) - len(quats) - 4 :][:4] == ["type2", "s", "s_d", "s_dd"]
    assert len(back["t"]) == len(tr.t) and np.all(np.diff(back["t"]) > 0)
    for j, a in enumerate(tr.actuator_names):
        assert np.allclose(back[f"tau_{a}"], tr.tau[:, j], rtol=1e-10, atol=1e-12 * scale)


# ---------------------------------------------------------------- the import graph


def _import_graph() -> dict[str, set[str]]:
    """crossing module -> crossing modules it imports (anywhere in the file, lazily too)."""
    import ast
    from pathlib import Path

    root = Path(crossing.__file__).resolve().parent
    mods = {}
    for f in root.rglob("*.py"):
        rel = f.relative_to(root.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = f
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        pkg = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
        tree = ast.parse(f.read_text())
        typing_only = {  # `if TYPE_CHECKING:` imports are annotations, never run
            id(n)
            for blk in ast.walk(tree)
            if isinstance(blk, ast.If) and getattr(blk.test, "id", None) == "TYPE_CHECKING"
            for n in ast.walk(blk)
        }
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1])
                    base = f"{base}.{node.module}" if node.module else base
                names = [base] + [f"{base}.{a.name}" for a in node.names]
            for n in names:
                while n and n not in mods:
                    n = n.rsplit(".", 1)[0] if "." in n else ""
                if n and n != m and n != "crossing":
                    graph[m].add(n)
                    # importing a submodule runs its packages' __init__ first
                    parent = n.rsplit(".", 1)[0]
                    # (not for a module inside that package: its __init__ already runs)
                    while (
                        parent != "crossing"
                        and parent in mods
                        and parent != m
                        and not m.startswith(parent + ".")
                    ):
                        graph[m].add(parent)
                        parent = parent.rsplit(".", 1)[0]
    return graph


def test_no_import_cycle_and_no_back_edge():
    graph = _import_graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(m, stack):
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n) :] + [n])
            elif n not in state:
                visit(n, [*stack, n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles
    # layers: the result type is a leaf; transcriptions never import methods or planning;
    # methods never import planning
    assert graph["crossing.solution"] == set()
    for m, deps in graph.items():
        if m.startswith("crossing.nlp"):
            assert not {d for d in deps if d.startswith(("crossing.methods", "crossing.planning"))}
        if m.startswith("crossing.methods"):
            assert "crossing.planning" not in deps, m
        if m.startswith("crossing.free_path"):  # the nlp method hands it the fixed planner
            assert not {d for d in deps if d.startswith(("crossing.methods", "crossing.planning"))}


def test_lower_layers_never_import_higher_ones():
    """planning below api/design/sweep/sim/cli; methods, nlp and the time optimum below
    planning; design below api, sweep and cli (lazy imports count)."""
    graph = _import_graph()

    def above(deps, *prefixes):
        return sorted(d for d in deps if d.startswith(prefixes))

    upper = ("crossing.api", "crossing.design", "crossing.sweep", "crossing.sim", "crossing.cli")
    for m, deps in graph.items():
        if m == "crossing.planning":
            assert not above(deps, *upper), m
        if m.startswith(
            ("crossing.methods", "crossing.nlp", "crossing.free_path", "crossing.time_optimal")
        ):
            assert not above(deps, "crossing.planning", *upper), m
        if m.startswith("crossing.design"):
            assert not above(deps, "crossing.api", "crossing.sweep", "crossing.cli"), m


def test_planning_refuses_payload_and_names_the_public_plan():
    p = crossing.load_problem("paminsa_thesis", ["plan.payload=[1,4]"])
    from crossing.planning import plan as plan_one

    with pytest.raises(crossing.ProblemError, match="crossing.plan") as e:
        plan_one(p)
    assert e.value.data["key"] == "plan.payload"


def test_no_shim_modules_left():
    """Former homes kept for importers are gone: the simulator is crossing.sim, and
    crossing.planning defines what it exports (no re-export of the sampling and result
    helpers, which live in crossing.sampling and crossing.solution)."""
    from pathlib import Path

    import crossing.planning as planning

    assert not (Path(crossing.__file__).resolve().parent / "simulate.py").exists()
    for name in planning.__all__:
        assert getattr(planning, name).__module__ == "crossing.planning", name
    for name in ("sample_law", "law_remarks", "locus_times", "residual_of_law", "refused"):
        assert name not in planning.__all__


def _file_import_graph(root=None) -> dict[str, set[str]]:
    """Every module of the project (crossing, robots, problems, benchmarks, tests) -> the
    project modules it imports. Every import counts: top level, inside functions, under
    ``TYPE_CHECKING`` (a circle hidden from the importer is still a circle), and the names
    a lazy re-export (a module ``__getattr__``) or ``importlib.import_module`` loads."""
    import ast
    from pathlib import Path

    root = Path(root or Path(crossing.__file__).resolve().parent.parent)
    mods = {}
    for top in ("crossing", "robots", "problems", "benchmarks", "tests"):
        for f in (root / top).rglob("*.py"):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = f
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, f in mods.items():
        tree = ast.parse(f.read_text())
        pkg = m if f.name == "__init__.py" else m.rpartition(".")[0]
        lazy = any(isinstance(d, ast.FunctionDef) and d.name == "__getattr__" for d in tree.body)
        loaded = {
            id(a)
            for n in ast.walk(tree)
            if isinstance(n, ast.Call) and ast.unparse(n.func).endswith("import_module")
            for a in n.args
        }
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                names = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names
                ]
            elif (
                isinstance(node, ast.Constant)
                and node.value in mods
                and (lazy or id(node) in loaded)
            ):
                names = [node.value]
            for n in names:
                while n and n not in mods:
                    n = n.rpartition(".")[0]
                if n and n != m:
                    graph[m].add(n)
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_between_any_two_files():
    """No circle in the file-level import graph of the project, tests included."""
    assert _circles(_file_import_graph()) == []


def test_the_circle_check_sees_hidden_circles(tmp_path):
    """The check finds circles hidden behind TYPE_CHECKING and behind a lazy re-export
    (the shapes of the former polynomial <-> piecewise_polynomial and benchmarks circles),
    and none in a tree without one."""
    pkg = tmp_path / "crossing"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "low.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from crossing.high import H\n"
    )
    (pkg / "high.py").write_text("from crossing.low import L\n")
    (pkg / "lazy.py").write_text(
        "import importlib\ndef __getattr__(name):\n"
        "    return getattr(importlib.import_module('crossing.user'), name)\n"
    )
    (pkg / "user.py").write_text("from . import lazy\n")
    (pkg / "leaf.py").write_text("import crossing.low\n")
    assert _circles(_file_import_graph(tmp_path)) == [
        ["crossing.high", "crossing.low"],
        ["crossing.lazy", "crossing.user"],
    ]
    (pkg / "low.py").write_text("L = 1\n")
    (pkg / "lazy.py").write_text("X = 1\n")
    assert _circles(_file_import_graph(tmp_path)) == []
