"""Repository hygiene: CI runs the README's test command; the numerical core imports without ROS."""
import ast
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def quick_start_commands():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```(?:bash|sh)?\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip() and not line.startswith("#")]


def test_quick_start_has_two_commands_and_ci_runs_the_test_one():
    cmds = quick_start_commands()
    assert len(cmds) == 2
    assert "pytest" in cmds[1] and "demo" in cmds[0]
    assert cmds[1] in (ROOT / ".ci/run").read_text()


def test_core_imports_without_ros():
    """Every module outside the [rclpy] layers (ros/, bench/) imports with rclpy and the *_msgs packages unavailable."""
    ros_layers = tuple(name for _, ros, names in documented_layers(ARCHITECTURE.read_text()) if ros
                       for name, _ in names)
    assert "rotor_twin.ros" in ros_layers
    code = (
        "import sys, importlib, pkgutil, re\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        f"        if re.fullmatch({ROS_IMPORT.pattern!r}, name.split('.')[0]):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import rotor_twin\n"
        "for m in pkgutil.walk_packages(rotor_twin.__path__, 'rotor_twin.'):\n"
        f"    if not any(m.name == r or m.name.startswith(r + '.') for r in {ros_layers!r}):\n"
        "        importlib.import_module(m.name)\n"
        "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


# ------------------------------------------------------------------ layers that point down (issue 18 item 2)
# The import graph of rotor_twin/, parsed with ast (no tool outside the repo), against the layer order
# written in docs/architecture.md.  The rules, stated in that page:
# - every import counts, at module level or inside a function (a lazy import is held to the same order);
# - an edge goes to the imported module, and to the __init__ of every package on its dotted path that does
#   not contain the importer (Python runs those); names read from a package (``from ..config import X``,
#   ``from . import read_yaml``) depend on its __init__, so its re-exports count;
# - imports built at run time (importlib.import_module) are not seen.
ARCHITECTURE = ROOT / "docs/architecture.md"
ROS_IMPORT = re.compile(r"(rclpy|rcl|rmw|rosidl|launch|launch_ros|rosbag2_py)(_\w+)?|\w+_(msgs|srvs|interfaces)")
"""Top-level names of ROS 2 Python packages (rclpy and its C layers, generated interfaces, launch, rosbag2_py)."""


def documented_layers(text):
    """[(layer, ros_allowed, [(name, planned)])] from the numbered list between the layers markers."""
    block = re.search(r"<!-- layers:[^\n]*-->\n(.*?)<!-- /layers -->", text, re.S)
    assert block, f"{ARCHITECTURE.name}: no '<!-- layers: ... -->' ... '<!-- /layers -->' block"
    layers = []
    for line in block.group(1).splitlines():
        m = re.match(r"\d+\. \*\*(\w+)\*\*( \[rclpy\])?: (.*)$", line)
        if m:
            names = re.findall(r"`([\w.]+)`( \(planned\))?", m.group(3))
            layers.append((m.group(1), bool(m.group(2)), [(n, bool(p)) for n, p in names]))
    return layers


def module_files(root, package):
    """{dotted module name: (path, is_package)} of every .py file of ``package`` under ``root``."""
    out = {}
    for p in sorted((root / package).rglob("*.py")):
        parts = list(p.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (p, is_pkg)
    return out


def import_edges(root, package):
    """({module: [(imported module, line)]}, {module: [(ROS package, line)]}) over every import."""
    mods = module_files(root, package)
    edges, ros = {}, {}

    def nearest(name):
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    for m, (path, is_pkg) in mods.items():
        own = m if is_pkg else m.rpartition(".")[0]
        out = edges.setdefault(m, [])

        def add(target, line, own=own, out=out):
            parts = target.split(".")
            for k in range(1, len(parts)):           # the __init__ of each package on the way in
                pkg = ".".join(parts[:k])
                if pkg in mods and not (own == pkg or own.startswith(pkg + ".")):
                    out.append((pkg, line))
            out.append((target, line))

        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] == package:
                        add(nearest(a.name), node.lineno)
                    elif ROS_IMPORT.fullmatch(a.name.split(".")[0]):
                        ros.setdefault(m, []).append((a.name, node.lineno))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = own.split(".")[:len(own.split(".")) - node.level + 1]
                    src = ".".join(base + ([node.module] if node.module else []))
                else:
                    src = node.module
                if src.split(".")[0] != package:
                    if ROS_IMPORT.fullmatch(src.split(".")[0]):
                        ros.setdefault(m, []).append((src, node.lineno))
                    continue
                for a in node.names:
                    sub = f"{src}.{a.name}"
                    if sub in mods:                                  # a submodule
                        add(sub, node.lineno)
                    else:                                            # a name read from a module or __init__
                        target = nearest(src)
                        for k in range(1, len(target.split("."))):
                            pkg = ".".join(target.split(".")[:k])
                            if pkg in mods and not (own == pkg or own.startswith(pkg + ".")):
                                out.append((pkg, node.lineno))
                        out.append((target, node.lineno))
    return {m: sorted({(t, ln) for t, ln in e if t != m}) for m, e in edges.items()}, ros


def layer_of(module, layers, package):
    """Index of the layer naming ``module`` or its longest enclosing package (the root names only itself)."""
    best = None
    for i, (_, _, names) in enumerate(layers):
        for name, _ in names:
            if module == name or (name != package and module.startswith(name + ".")):
                if best is None or len(name) > len(best[1]):
                    best = (i, name)
    return None if best is None else best[0]


def cycles(edges):
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w, _ in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return sorted(out)


def layer_problems(root, package, layers):
    """Every broken rule, one line each: unplaced or unknown modules, cycles, upward and ROS imports."""
    mods = module_files(root, package)
    edges, ros = import_edges(root, package)
    problems = []
    for _, _, names in layers:
        for name, planned in names:
            if planned and name in mods:
                problems.append(f"{name}: exists now; drop its '(planned)' in {ARCHITECTURE.name}")
            elif not planned and name not in mods:
                problems.append(f"{name}: listed in {ARCHITECTURE.name} but no such module or package")
    where = {m: layer_of(m, layers, package) for m in mods}
    problems += [f"{m}: in no layer of {ARCHITECTURE.name}" for m, i in where.items() if i is None]
    for comp in cycles(edges):
        problems.append("import cycle: " + " <-> ".join(comp))
    for m, targets in edges.items():
        for t, line in targets:
            if where[m] is not None and where[t] is not None and where[t] > where[m]:
                problems.append(f"{mods[m][0].relative_to(root)}:{line}: {m} (layer {layers[where[m]][0]}) imports "
                                f"{t} (layer {layers[where[t]][0]}, above it)")
    for m, found in ros.items():
        if where[m] is None or not layers[where[m]][1]:
            for name, line in found:
                problems.append(f"{mods[m][0].relative_to(root)}:{line}: {m} imports the ROS package {name}; only "
                                "the [rclpy] layers may")
    return problems


def test_the_import_graph_follows_the_documented_layers():
    """0 cycles, 0 imports against the layer order, 0 ROS imports outside ros/ and bench/, every module placed."""
    layers = documented_layers(ARCHITECTURE.read_text())
    assert [name for name, _, _ in layers][:2] == ["base", "config"] and len(layers) >= 10
    problems = layer_problems(ROOT, "rotor_twin", layers)
    assert not problems, "\n".join(problems)


def test_the_layer_check_finds_what_it_is_for(tmp_path):
    """The checker on a made-up package reports each kind of problem it exists to find, and nothing else."""
    files = {"__init__.py": "",
             "low.py": "def f():\n    from .high import g  # lazy, upward\n",
             "high.py": "from .low import f\n",
             "a/__init__.py": "from .x import X\nVALUE = 2\n",
             "a/x.py": "from . import helper\nfrom . import VALUE\nX = VALUE\n",   # reads its package's __init__
             "a/helper.py": "",
             "b.py": "import rclpy\nfrom std_msgs.msg import Float64\nimport pkg.a.x\n",
             "node.py": "from rclpy.node import Node\nfrom .b import rclpy\n",
             "stray.py": "",
             "loose.py": "from .a import helper\n"}
    for name, text in files.items():
        (tmp_path / "pkg" / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "pkg" / name).write_text(text)
    doc = ("<!-- layers: -->\n1. **base**: `pkg`, `pkg.low`, `pkg.gone` (planned)\n2. **mid**: `pkg.high`, `pkg.a`, "
           "`pkg.b`, `pkg.missing`\n3. **top** [rclpy]: `pkg.node`, `pkg.stray` (planned)\n<!-- /layers -->\n")
    problems = layer_problems(tmp_path, "pkg", documented_layers(doc))
    expected = {"pkg.stray: exists now", "pkg.missing: listed", "pkg.loose: in no layer",
                "import cycle: pkg.a <-> pkg.a.x", "import cycle: pkg.high <-> pkg.low",
                "pkg/low.py:2: pkg.low (layer base) imports pkg.high (layer mid, above it)",
                "pkg/b.py:1: pkg.b imports the ROS package rclpy",
                "pkg/b.py:2: pkg.b imports the ROS package std_msgs.msg"}
    assert len(problems) == len(expected), "\n".join(problems)
    for e in expected:
        assert any(p.startswith(e) for p in problems), (e, problems)
