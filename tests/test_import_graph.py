"""The module graph: no import cycle between crackscale's modules, the leaf rule, and a
light ``dem`` (no plotting library behind ``dem.simulate``)."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("compare", "dem", "crackvision")


def _modules() -> dict[str, Path]:
    found = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    found["_crackscale_io"] = ROOT / "_crackscale_io.py"  # the shared write path
    return found


def _imports(path: Path, module: str, modules) -> set[str]:
    """Our modules that ``module`` imports anywhere in its file (functions included)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            # "from pkg import sub" names the submodule when there is one.
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                     for a in node.names]
        else:
            continue
        out.update(n for n in names if n in modules and n != module)
    return out


def _graph():
    modules = _modules()
    return {m: _imports(p, m, modules) for m, p in modules.items()}


def _cycle(graph):
    """One import cycle as a list of modules, or None (depth-first search)."""
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                return stack[stack.index(n):] + [n]
            if n not in state and (found := visit(n)):
                return found
        state[m] = "done"
        stack.pop()
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_the_cycle_finder_finds_a_hand_made_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_no_import_cycle_between_modules():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_dem_and_crackvision_never_import_each_other():
    graph = _graph()
    assert graph["_crackscale_io"] == set()  # below all three packages
    for module, deps in graph.items():
        top = module.split(".")[0]
        other = {"dem": "crackvision", "crackvision": "dem"}.get(top)
        assert not any(d.split(".")[0] in (other, "compare") for d in deps if other), (
            f"{module} imports {sorted(deps)}")


def test_a_simulation_does_not_import_matplotlib():
    # Every sweep worker simulates and summarises (N_crack needs the packing geometry);
    # none of that may load a plotting library.
    code = ("import sys, dem; r = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, "
            "friction=0.05, disk_radius=3)); r.summary(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"


def test_dem_render_is_the_renderer_function_and_its_module_is_dem_rendering():
    import dem
    import dem.rendering

    assert callable(dem.render) and dem.render is dem.rendering.render
