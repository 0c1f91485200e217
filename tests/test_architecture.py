"""The package's structural rules, checked on its source with ``ast`` (no module is imported).

Three rules of the project's design (one-way data flow, public seams, pure math modules):

(a) **No import cycle** among omni_gym modules. The graph has an edge ``m -> n`` for every
    *module-level* import in ``m`` (also inside ``if``/``try`` at module level, but not inside
    ``if TYPE_CHECKING:`` blocks, which never run, nor inside functions, which run late) of an
    omni_gym module ``n``: ``import omni_gym.x.y`` and ``from omni_gym.x import y`` give
    ``omni_gym.x.y`` when that is a module, else the package ``omni_gym.x``. Importing a
    submodule also runs its packages' ``__init__``; those implied edges are not counted
    (as import-linter does), else every package ``__init__`` that re-exports would be a cycle.

(b) **No access to another module's underscore names.** A name is private when it starts
    with one underscore and is not a dunder (``_x``, not ``__init__``). Flagged:

    - ``from omni_gym.x import _name`` (absolute or relative);
    - ``x._name`` where ``x`` is bound to an omni_gym module by an import;
    - ``obj._attr`` and ``getattr(obj, "_attr")`` on any other object, *except* when ``obj``
      is

      1. ``self`` or ``cls`` (the first parameter of a method), or ``super()``;
      2. inside a method of class ``C``: a name annotated as ``C`` (``other: C``,
         ``other: C | None``, ``"C"``) or assigned in that function from ``C(...)``,
         ``cls(...)``, ``type(self)(...)``, ``cls.__new__(cls)``, ``object.__new__(cls)``,
         ``copy.copy(self)`` or ``copy.deepcopy(self)``: the same class's own instance;
      3. a ``namedtuple`` method (``_replace``, ``_asdict``, ``_fields``, ``_make``), which is
         public API despite the underscore.

    So a module may touch its own classes' privates only through ``self`` / same-class
    instances; an object of another class, even one of the same module, is reached through
    public attributes and methods. ``self._a._b`` is flagged: ``self._a`` is another object.

(c) **Math modules stay free of simulation and RL frameworks**: ``omni_gym/model``,
    ``omni_gym/control`` and ``omni_gym/benchmark/metrics.py`` import neither gymnasium nor
    pymunk, anywhere in the file (also lazily inside functions), nor an omni_gym module that
    does so at module level (the chain is printed).

:func:`violations` returns every offending place as text (``module:line: what``); the tests
print them. Rule (b) is being cleared by several engineers at once, so its test compares the
places found with :data:`ALLOWED_PRIVATE_ACCESS`: a new violation fails, and so does an allowed
one that no longer occurs, so the list can only shrink (the lead empties it at integration).
"""

from __future__ import annotations

import ast
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "omni_gym"
#: Frameworks the math modules must not import.
FRAMEWORKS = ("gymnasium", "pymunk")
#: Underscore names that are public API (namedtuple methods).
PUBLIC_UNDERSCORE = frozenset({"_replace", "_asdict", "_fields", "_make", "_field_defaults"})
#: Constructors that return an instance of the enclosing class (rule (b) 2).
SELF_COPIES = frozenset({"copy.copy", "copy.deepcopy", "object.__new__", "cls.__new__"})


def is_private(name: str) -> bool:
    """``_x`` but not ``__x__`` nor ``_``."""
    return name.startswith("_") and not name.endswith("__") and name != "_"


def module_name(path: Path, root: Path) -> str:
    """Dotted module name of a source file under the package folder ``root``."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@dataclass
class Module:
    """One parsed source file."""

    name: str
    path: Path
    tree: ast.Module
    is_package: bool

    def resolve(self, level: int, target: str | None) -> str:
        """The absolute name of a (possibly relative) ``from`` import's module."""
        if level == 0:
            return target or ""
        base = self.name.split(".")
        if not self.is_package:
            base = base[:-1]
        base = base[: len(base) - (level - 1)]
        return ".".join([*base, target] if target else base)


def parse_package(root: Path) -> dict[str, Module]:
    """Every ``.py`` file under ``root``, parsed, by module name."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        name = module_name(path, root)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        modules[name] = Module(name, path, tree, path.name == "__init__.py")
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def module_level_imports(tree: ast.Module) -> Iterator[ast.Import | ast.ImportFrom]:
    """Imports executed when the module is imported (not in functions or TYPE_CHECKING)."""
    stack: list[ast.stmt] = list(reversed(tree.body))
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.If):
            if not _is_type_checking(node.test):
                stack.extend(reversed(node.body))
            stack.extend(reversed(node.orelse))
        elif isinstance(node, ast.Try):
            for block in (node.body, *(h.body for h in node.handlers), node.orelse):
                stack.extend(reversed(block))
            stack.extend(reversed(node.finalbody))
        elif isinstance(node, ast.With):
            stack.extend(reversed(node.body))


def imported_modules(
    mod: Module, node: ast.Import | ast.ImportFrom, modules: dict[str, Module]
) -> list[str]:
    """The omni_gym modules one import statement names (see rule (a))."""
    root = next(iter(modules)).split(".")[0]
    out = []
    if isinstance(node, ast.Import):
        out = [a.name for a in node.names]
    else:
        base = mod.resolve(node.level, node.module)
        for a in node.names:
            sub = f"{base}.{a.name}"
            out.append(sub if sub in modules else base)
    return [m for m in out if m == root or m.startswith(root + ".")]


def import_graph(modules: dict[str, Module]) -> dict[str, list[tuple[str, int]]]:
    """Module -> [(imported omni_gym module, line)] of the module-level imports."""
    graph: dict[str, list[tuple[str, int]]] = {m: [] for m in modules}
    for name, mod in modules.items():
        for node in module_level_imports(mod.tree):
            for target in imported_modules(mod, node, modules):
                if target in modules and target != name:
                    graph[name].append((target, node.lineno))
    return graph


def find_cycles(graph: dict[str, list[tuple[str, int]]]) -> list[list[tuple[str, int]]]:
    """One cycle per strongly connected component (Tarjan), as [(module, line of its import)]."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w, _ in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    cycles = []
    for comp in components:
        members = set(comp)
        # shortest path back to the start inside the component (breadth first)
        start = comp[0]
        prev: dict[str, tuple[str, int]] = {}
        frontier = [start]
        found: tuple[str, int] | None = None
        while frontier and found is None:
            nxt = []
            for v in frontier:
                for w, line in graph[v]:
                    if w == start:
                        found = (v, line)
                        break
                    if w in members and w not in prev:
                        prev[w] = (v, line)
                        nxt.append(w)
                if found:
                    break
            frontier = nxt
        assert found is not None
        path = [found]
        while path[-1][0] != start:
            path.append(prev[path[-1][0]])
        cycles.append(path[::-1])
    return cycles


def _annotation_names(node: ast.expr | None) -> set[str]:
    """Class names an annotation mentions (``C``, ``C | None``, ``"C"``, ``Optional[C]``)."""
    if node is None:
        return set()
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        try:
            return _annotation_names(ast.parse(node.value, mode="eval").body)
        except SyntaxError:
            return set()
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _dotted(node: ast.expr) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    return ""


def _same_class_names(func: ast.FunctionDef | ast.AsyncFunctionDef, cls_name: str) -> set[str]:
    """Names that hold an instance of the enclosing class ``cls_name`` (rule (b) 1-2)."""
    args = [*func.args.posonlyargs, *func.args.args, *func.args.kwonlyargs]
    names = {"self", "cls"}
    if args:
        names.add(args[0].arg)  # the method's receiver, whatever it is called
    names |= {a.arg for a in args if cls_name in _annotation_names(a.annotation)}
    for node in ast.walk(func):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and cls_name in _annotation_names(node.annotation)
        ):
            names.add(node.target.id)
        value = node.value if isinstance(node, ast.Assign | ast.AnnAssign) else None
        if isinstance(value, ast.Call):
            callee = _dotted(value.func)
            is_type_self = isinstance(value.func, ast.Call) and _dotted(value.func.func) == "type"
            if callee in {cls_name, "cls", *SELF_COPIES} or is_type_self:
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return names


class _PrivateAccess(ast.NodeVisitor):
    """Collects rule (b) violations of one module."""

    def __init__(self, mod: Module, modules: dict[str, Module]) -> None:
        self.mod = mod
        self.found: list[str] = []
        self.module_aliases: set[str] = set()
        self.allowed: list[set[str]] = [set()]
        self.classes: list[str] = []
        root = mod.name.split(".")[0]
        for node in ast.walk(mod.tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] == root:
                        self.module_aliases.add(a.asname or a.name.split(".")[0])
            elif isinstance(node, ast.ImportFrom):
                base = mod.resolve(node.level, node.module)
                for a in node.names:
                    if f"{base}.{a.name}" in modules:
                        self.module_aliases.add(a.asname or a.name)
                    elif is_private(a.name) and base.split(".")[0] == root:
                        self.report(node, f"imports {a.name} from {base}")

    def report(self, node: ast.AST, what: str) -> None:
        self.found.append(f"{self.mod.name}:{getattr(node, 'lineno', 0)}: {what}")

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        self.classes.append(node.name)
        self.allowed.append(set())  # a class body does not see its methods' receivers
        self.generic_visit(node)
        self.allowed.pop()
        self.classes.pop()

    def _visit_function(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
        inner = self.allowed[-1]
        if self.classes:
            inner = inner | _same_class_names(node, self.classes[-1])
        self.allowed.append(inner)
        self.generic_visit(node)
        self.allowed.pop()

    visit_FunctionDef = _visit_function
    visit_AsyncFunctionDef = _visit_function

    def _check(self, node: ast.AST, receiver: ast.expr, attr: str) -> None:
        if not is_private(attr) or attr in PUBLIC_UNDERSCORE:
            return
        if isinstance(receiver, ast.Name) and receiver.id in self.allowed[-1]:
            return
        if isinstance(receiver, ast.Call) and _dotted(receiver.func) == "super":
            return
        text = ast.unparse(receiver)
        if isinstance(receiver, ast.Name) and receiver.id in self.module_aliases:
            self.report(node, f"reads {attr} of module {text}")
        else:
            self.report(node, f"reads {attr} of {text}")

    def visit_Attribute(self, node: ast.Attribute) -> None:
        self._check(node, node.value, node.attr)
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> None:
        is_attr_call = _dotted(node.func) in {"getattr", "setattr", "hasattr", "delattr"}
        if is_attr_call and len(node.args) >= 2:
            name = node.args[1]
            if isinstance(name, ast.Constant) and isinstance(name.value, str):
                self._check(node, node.args[0], name.value)
        self.generic_visit(node)


def private_accesses(modules: dict[str, Module]) -> list[str]:
    """Rule (b): every access to an underscore name outside its owner (see the docstring)."""
    out = []
    for mod in modules.values():
        visitor = _PrivateAccess(mod, modules)
        visitor.visit(mod.tree)
        out += visitor.found
    return out


def _all_imports(tree: ast.Module) -> Iterator[tuple[str, int]]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from ((a.name, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module, node.lineno


def is_math_module(name: str) -> bool:
    """``omni_gym.model.*``, ``omni_gym.control.*`` and ``omni_gym.benchmark.metrics``."""
    parts = name.split(".")[1:]
    return parts[:1] in (["model"], ["control"]) or parts == ["benchmark", "metrics"]


def framework_imports(modules: dict[str, Module]) -> list[str]:
    """Rule (c): frameworks imported by a math module, directly or through omni_gym modules."""
    direct = {
        name: [(m, line) for m, line in _all_imports(mod.tree) if m.split(".")[0] in FRAMEWORKS]
        for name, mod in modules.items()
    }
    toplevel = {
        name: [
            (m, node.lineno)
            for node in module_level_imports(mod.tree)
            for m in (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if node.level == 0
                else []
            )
            if m.split(".")[0] in FRAMEWORKS
        ]
        for name, mod in modules.items()
    }
    graph = import_graph(modules)
    out = []
    for name in sorted(n for n in modules if is_math_module(n)):
        out += [f"{name}:{line}: imports {m}" for m, line in direct[name]]
        # breadth first through module-level omni_gym imports to one that imports a framework
        prev: dict[str, tuple[str, int]] = {name: ("", 0)}
        frontier = [name]
        while frontier:
            nxt = []
            for v in frontier:
                for w, line in graph[v]:
                    if w in prev:
                        continue
                    prev[w] = (v, line)
                    nxt.append(w)
                    if toplevel[w]:
                        chain = [w]
                        while prev[chain[-1]][0] != name:
                            chain.append(prev[chain[-1]][0])
                        first_line = prev[chain[-1]][1]
                        via = " -> ".join(reversed(chain))
                        fw = ", ".join(m for m, _ in toplevel[w])
                        out.append(f"{name}:{first_line}: imports {fw} through {via}")
            frontier = nxt
    return out


@dataclass
class Violations:
    """What :func:`violations` finds, each entry an offending place as text."""

    cycles: list[str] = field(default_factory=list)
    private_access: list[str] = field(default_factory=list)
    framework_imports: list[str] = field(default_factory=list)


def violations(root: Path = PACKAGE) -> Violations:
    """Check the package under ``root`` (default: this repository's omni_gym) by rules (a)-(c)."""
    modules = parse_package(root)
    cycles = [
        " -> ".join(f"{m} (line {line})" for m, line in cycle) + f" -> {cycle[0][0]}"
        for cycle in find_cycles(import_graph(modules))
    ]
    return Violations(cycles, private_accesses(modules), framework_imports(modules))


def split_place(place: str) -> tuple[str, str]:
    """``module:line: what`` -> ``(module, what)`` (the allow-list survives edits above a line)."""
    module, _, rest = place.partition(":")
    return module, rest.partition(": ")[2]


#: Rule (b) places that are allowed, by module, without line numbers, one entry per occurrence.
#: Empty: no module reads another module's underscore names. The mechanism stays for a
#: temporary, reviewed exception (an entry that no longer occurs fails too).
ALLOWED_PRIVATE_ACCESS: dict[str, tuple[str, ...]] = {}


def allow_list_report(places: list[str], allowed: dict[str, tuple[str, ...]]) -> str:
    """What is wrong with ``places`` against an allow-list: new places, and fixed entries."""
    found = Counter(split_place(p) for p in places)
    allowed_count = Counter((m, what) for m, whats in allowed.items() for what in whats)
    extra = found - allowed_count
    # every occurrence of a kind found more often than allowed (which one is new is moot)
    new = [p for p in places if extra[split_place(p)] > 0]
    gone = [f"{m}: {what}" for m, what in sorted((allowed_count - found).elements())]
    message = ""
    if new:
        message += "underscore names read outside their owner:\n" + "\n".join(new) + "\n"
    if gone:
        message += "fixed, so remove from ALLOWED_PRIVATE_ACCESS:\n" + "\n".join(gone) + "\n"
    return message


def test_no_private_access_beyond_the_shrinking_allow_list() -> None:
    message = allow_list_report(violations().private_access, ALLOWED_PRIVATE_ACCESS)
    assert not message, message


def test_allow_list_refuses_new_places_and_fixed_entries() -> None:
    allowed = {"omni_gym.a": ("reads _x of b", "reads _x of b", "reads _y of b")}
    places = ["omni_gym.a:3: reads _x of b", "omni_gym.a:5: reads _y of b"]
    assert allow_list_report(places, allowed) == (
        "fixed, so remove from ALLOWED_PRIVATE_ACCESS:\nomni_gym.a: reads _x of b\n"
    )
    places += ["omni_gym.a:7: reads _x of b", "omni_gym.a:9: reads _x of b"]
    assert allow_list_report(places, allowed) == (
        "underscore names read outside their owner:\n"
        "omni_gym.a:3: reads _x of b\nomni_gym.a:7: reads _x of b\nomni_gym.a:9: reads _x of b\n"
    )
    assert allow_list_report(places[:3], allowed) == ""


def test_no_import_cycle() -> None:
    cycles = violations().cycles
    assert not cycles, "import cycles among omni_gym modules:\n" + "\n".join(cycles)


def test_math_modules_import_neither_gymnasium_nor_pymunk() -> None:
    found = violations().framework_imports
    assert not found, "math modules importing a framework:\n" + "\n".join(found)


def test_the_checks_find_planted_violations(tmp_path: Path) -> None:
    pkg = tmp_path / "omni_gym"
    (pkg / "control").mkdir(parents=True)
    (pkg / "envs").mkdir()
    files = {
        "__init__.py": "",
        "control/__init__.py": "",
        "envs/__init__.py": "",
        "control/a.py": "from omni_gym.envs import b\nimport gymnasium\n",
        "envs/b.py": (
            "import pymunk\nfrom omni_gym.control.a import _hidden\n"
            "from omni_gym.control import a\n"
            "x = a._secret\n"
            "class C:\n"
            "    def ok(self, other: 'C', obj: object) -> None:\n"
            "        twin = type(self)()\n"
            "        self._a, other._a, twin._a, super()._a, obj._replace()\n"
            "        obj._bad\n"
            "        getattr(obj, '_worse')\n"
            "def f(c: C) -> None:\n"
            "    c._a\n"
        ),
    }
    for name, text in files.items():
        (pkg / name).write_text(text, encoding="utf-8")
    found = violations(pkg)
    assert found.cycles == [
        "omni_gym.control.a (line 1) -> omni_gym.envs.b (line 2) -> omni_gym.control.a"
    ]
    assert found.framework_imports == [
        "omni_gym.control.a:2: imports gymnasium",
        "omni_gym.control.a:1: imports pymunk through omni_gym.envs.b",
    ]
    assert found.private_access == [
        "omni_gym.envs.b:2: imports _hidden from omni_gym.control.a",
        "omni_gym.envs.b:4: reads _secret of module a",
        "omni_gym.envs.b:9: reads _bad of obj",
        "omni_gym.envs.b:10: reads _worse of obj",
        "omni_gym.envs.b:12: reads _a of c",
    ]
