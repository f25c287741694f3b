"""No module of ej_drake reads a private attribute of another module's object.

What experiments and analysis need from a controller or a plant is public (a
read-only property or a method); this test keeps it so by scanning every
``ej_drake/**/*.py`` with :mod:`ast`.

The rule. A *private name* is an attribute name that starts with ``_`` and is not
a dunder (``__x__``). Every read ``X._name`` (an attribute load, including a call
``X._name(...)``) and every ``getattr``/``hasattr`` of ``X`` with a constant
private name is a finding unless

1. ``X`` is the bare name ``self`` or ``cls`` (an object's own attribute), or
2. ``_name`` is *defined in the same module*: assigned as ``self._name`` or
   ``cls._name`` somewhere in the module, or bound in the body of a class of the
   module (a method ``def _name``, a class attribute ``_name = ...``). This is the
   static stand-in for "X's class is defined in this module": a template
   system's ``_construct_copy(self, other)`` reading ``other._cfg``, a helper
   ``Impl._construct(self, ...)``. It can let through a read of another module's
   object whose private name happens to be defined here too; it never flags an
   access the module owns.
3. It is listed in :data:`ALLOWED` (a third-party or standard-library private
   API that cannot be avoided, each with its reason), or in :data:`PENDING` (a
   finding in a module outside the change that made the rule; each must still be
   there, so the list only shrinks).

Module-level private names (``module._helper``) count like any other attribute.
Stores are not reads and are not flagged (the port contract's
``declare_contract_ports(system, ...)`` sets ``system._measured_port`` on the
controller it declares ports for, as its docstring says). Tests, benchmarks and
tutorials are not scanned.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "ej_drake"

#: (module path relative to ej_drake/, the access as ast.unparse writes it) -> reason
ALLOWED = {
    ("viz/live.py", "os._exit"): (
        "standard library: exit without interpreter teardown (Drake's Meshcat server "
        "thread join), documented in live.py; os._exit is the only API for it"
    ),
    ("cli/main.py", "os._exit"): (
        "standard library: a signal during interpreter teardown after the command "
        "finished exits with the command's own code at once (cli.main._exit_on_late_"
        "signals), and an interrupted command whose threads hang exits too "
        "(_exit_if_threads_hang); os._exit is the only API for an exit without teardown"
    ),
    ("cli/main.py", "atexit._run_exitfuncs"): (
        "standard library: an interrupted command runs its exit functions, then ends "
        "without the interpreter's teardown (cli.main._end_interrupted); the atexit "
        "module has no public way to run them before os._exit"
    ),
    ("report/reproduce.py", "getattr(pool, '_processes')"): (
        "standard library: concurrent.futures.ProcessPoolExecutor has no public list of "
        "its worker processes; reproduce.py stops them on Ctrl-C (read with a default)"
    ),
}

#: Findings still to be made public (none: every read goes through a public name).
PENDING: dict = {}

_ATTR_FUNCS = {"getattr", "hasattr"}


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _own(node) -> bool:
    return isinstance(node, ast.Name) and node.id in ("self", "cls")


def defined_names(tree: ast.AST) -> set:
    """Private names a module defines: ``self._x`` / ``cls._x`` targets and names
    bound in a class body (methods, class attributes)."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            if _own(node.value):
                names.add(node.attr)
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    names.add(item.name)
                elif isinstance(item, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                    targets = item.targets if isinstance(item, ast.Assign) else [item.target]
                    for t in targets:
                        for n in ast.walk(t):
                            if isinstance(n, ast.Name):
                                names.add(n.id)
    return {n for n in names if _private(n)}


def private_reads(source: str) -> list:
    """[(line, access)] of the findings of the rule (1.-2. of the module docstring)
    in one module's source."""
    tree = ast.parse(source)
    defined = defined_names(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            if isinstance(node.ctx, ast.Load) and not _own(node.value) and node.attr not in defined:
                found.append((node.lineno, ast.unparse(node)))
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in _ATTR_FUNCS
            and len(node.args) >= 2
            and isinstance(node.args[1], ast.Constant)
            and isinstance(node.args[1].value, str)
            and _private(node.args[1].value)
        ):
            if not _own(node.args[0]) and node.args[1].value not in defined:
                call = ast.Call(func=node.func, args=node.args[:2], keywords=[])
                found.append((node.lineno, ast.unparse(call)))
    return found


def _scan() -> dict:
    """(module, access) -> [lines] over the whole package."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        for line, access in private_reads(path.read_text(encoding="utf-8")):
            out.setdefault((rel, access), []).append(line)
    return out


def test_no_module_reads_another_modules_private_attributes():
    found = _scan()
    bad = {k: v for k, v in found.items() if k not in ALLOWED and k not in PENDING}
    assert not bad, "private attributes of other modules' objects read:\n" + "\n".join(
        f"  ej_drake/{rel}:{','.join(map(str, lines))}: {access}"
        for (rel, access), lines in sorted(bad.items())
    )


@pytest.mark.parametrize("key", sorted(ALLOWED) + sorted(PENDING))
def test_every_exception_is_still_needed(key):
    assert key in _scan(), f"{key} is no longer found: remove it from the list"


@pytest.mark.parametrize(
    "source, expected",
    [
        ("x = obj._gain\n", ["obj._gain"]),
        ("x = self.ctrl._KP\n", ["self.ctrl._KP"]),
        ("x = getattr(obj, '_gain', None)\n", ["getattr(obj, '_gain')"]),
        ("x = mod._helper()\n", ["mod._helper"]),
        ("x = self._gain + cls._n\n", []),
        ("x = obj.__class__\n", []),
        ("x = obj.gain\n", []),
        ("obj._gain = 1\n", []),  # a store, not a read
        # defined in this module: an attribute of its own class, a method
        (
            "class A:\n    def __init__(self):\n        self._k = 1\n"
            "    def copy(self, other):\n        return other._k\n",
            [],
        ),
        ("class A:\n    def _make(self):\n        pass\n\nA._make(None)\n", []),
        # defined somewhere else: a finding even if the class has the name publicly
        ("class A:\n    k = 1\n\ndef f(a):\n    return a._k\n", ["a._k"]),
    ],
)
def test_the_rule(source, expected):
    assert [a for _, a in private_reads(source)] == expected
