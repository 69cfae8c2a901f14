"""The layers of the README's "Layout" hold: a module imports only from its own layer or below, and no
module imports another module's private name."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "shapegrasp"

LAYERS = [  # bottom first
    {"errors", "checks", "registry", "_files", "kernels"},
    {"contours", "outline", "segmentation", "polar", "shapes", "soft_objects"},
    {"selection", "reach", "hands", "kinematics"},
    {"simulation", "fakesim", "drivers", "cameras", "recording"},
    {"shaping", "tracking", "metrics", "control"},
    {"experiment", "robot", "tasksetup", "runrecord"},
    # __init__: the package's face, exports the API
    {"cli", "__main__", "setup_gui", "setup_session", "bench", "plotting", "__init__"},
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}
# plotting draws any record: the task runners (a layer below it) may call it
ALLOWED_UP = {("experiment", "plotting"), ("robot", "plotting")}


def _top(path):
    rel = path.relative_to(SRC).with_suffix("")
    return rel.parts[0]


def _dotted(path):
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path):
    tree = ast.parse(path.read_text())
    pkg = path.relative_to(SRC).parent.parts
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(pkg[: len(pkg) - node.level + 1])
            target = base + (node.module.split(".") if node.module else [])
            names = [a.name for a in node.names]
            if not target:  # "from . import x" at the top
                for n in names:
                    yield n, n, []
            else:
                yield target[0], ".".join(target), names
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("shapegrasp."):
            parts = node.module.split(".")[1:]
            yield parts[0], ".".join(parts), [a.name for a in node.names]


def test_imports_go_down_the_layers_and_never_take_private_names():
    bad, private = [], []
    for path in SRC.rglob("*.py"):
        me = _top(path)
        if me not in RANK:
            bad.append(f"{path.relative_to(SRC)} is in no layer")
            continue
        for top, module, names in _imports(path):
            if top not in RANK:
                continue
            if RANK[top] > RANK[me] and (me, top) not in ALLOWED_UP and top != me:
                bad.append(f"{path.relative_to(SRC)} imports {module} (layer {RANK[top]} > {RANK[me]})")
            if module != _dotted(path):
                private += [f"{path.relative_to(SRC)} imports {module}.{n}" for n in names
                            if n.startswith("_") and not n.startswith("__")]
    assert not bad, "\n".join(bad)
    assert not private, "\n".join(private)
