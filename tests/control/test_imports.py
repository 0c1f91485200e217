"""omni_gym.control is pure math: no pymunk, no gymnasium, nothing downstream, no private names."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

CONTROL = Path(__file__).resolve().parents[2] / "omni_gym" / "control"
MODULES = sorted(CONTROL.glob("*.py"))
#: What control/ may import from omni_gym: itself and what lies upstream of it (DESIGN.md).
UPSTREAM = (
    "omni_gym.control",
    "omni_gym.model",
    "omni_gym.compiler",
    "omni_gym.validation",
    "omni_gym.types",
)


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """``(module, imported names)`` of every import statement in ``path``."""
    found: list[tuple[str, list[str]]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.append((node.module, [alias.name for alias in node.names]))
    return found


def test_the_modules_are_found() -> None:
    assert {"saturation.py", "safety.py", "safety_kernels.py", "sns.py"} <= {
        p.name for p in MODULES
    }


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_control_imports_neither_pymunk_nor_gymnasium_nor_downstream(path: Path) -> None:
    for module, _ in _imports(path):
        top = module.split(".")[0]
        assert top not in ("pymunk", "gymnasium", "pygame"), f"{path.name} imports {module}"
        if top == "omni_gym":
            assert module.startswith(UPSTREAM), f"{path.name} imports {module} (downstream)"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_control_reads_no_other_modules_private_names(path: Path) -> None:
    for module, names in _imports(path):
        private = [n for n in names if n.startswith("_") and module != "__future__"]
        assert not private, f"{path.name} imports {private} from {module}"
