"""Scalar types every ej-drake system supports (docs/scalars.md).

Systems are ``TemplateSystem``s over float and AutoDiffXd only, so that
``Linearize`` and ``ToAutoDiffXd()`` work. Leaving Expression out keeps Drake
from probing feedthrough symbolically through code that is not symbolic (our
springs and the numba dynamics core); feedthrough is declared explicitly with
``prerequisites_of_calc`` instead. Use::

    @template_system("Name_", __name__)
"""

import sys

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.scalar_conversion import TemplateSystem

#: The scalar types of every ej-drake TemplateSystem: float and AutoDiffXd.
SCALARS = [float, AutoDiffXd]


def template_system(name: str, module: str, T_list=SCALARS):
    """``TemplateSystem.define(name, T_list=T_list)`` in module ``module`` (pass
    ``__name__``). Naming the module spares pydrake's inference of it from the call
    stack, ``inspect.stack()``, which reads the source of every frame: at import
    time, under the import machinery's frames, that took about 40 ms a system, 0.45
    s of every process's start."""
    return TemplateSystem.define(name, T_list=T_list, scope=sys.modules[module])


def float_classes(namespace: dict, **templates):
    """``(__getattr__, __dir__)`` for a module (``namespace``: its ``globals()``;
    PEP 562) that gives the float class of each template, ``Name =
    templates["Name"][None]``, when the name is first read, and lists the names (for
    autodoc and tab completion). Use at the end of the defining module (and of a
    package ``__init__`` that re-exports)::

        __getattr__, __dir__ = float_classes(globals(), Name=Name_)

    Inside the package, write ``Name_[None]`` where the class is used, so that no
    module-level import makes it early.

    Why: each instantiation runs pydrake's ``inspect.stack()`` (for the scalar
    conversion methods it adds), whose cost grows with the frames that have no
    source file. Under the import machinery's frames that was about 35 ms a system,
    for every system of the package, at every start; on first use it is paid once for
    the systems a program uses (0.5-3 ms measured from a script; tens of ms from
    ``python -c`` or a notebook cell).

    pydrake names an instantiation ``Name_𝓣float𝓤`` and pickles the class by that
    name; reading such a name makes every instantiation of its template, so that a
    class pickled in one process loads in another."""
    module = namespace["__name__"]

    def __getattr__(name: str):
        template = templates.get(name)
        if template is not None:
            return template[None]
        for template in templates.values():
            if name.startswith(template.name + "\U0001d4e3"):  # pydrake's mangled name
                for param in template.param_list:
                    template[param]
                if name in namespace:
                    return namespace[name]
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(namespace) | set(templates))

    return __getattr__, __dir__
