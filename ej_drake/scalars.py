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


def float_classes(namespace: dict, **templates) -> None:
    """Give a module (``namespace``: its ``globals()``) the float class of each
    template, ``Name = templates["Name"][None]``, made when the name is first read
    (PEP 562 ``__getattr__``; ``__dir__`` lists the names, for autodoc and tab
    completion). Made at import time, each cost pydrake's ``inspect.stack()`` under
    the import machinery's frames, about 35 ms; on first use, well under 1 ms. At the
    end of the defining module (and of a package ``__init__`` that re-exports)::

        float_classes(globals(), Name=Name_)

    Inside the package, write ``Name_[None]`` where the class is used, so that no
    module-level import makes it early."""
    module = namespace["__name__"]

    def __getattr__(name: str):
        template = templates.get(name)
        if template is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        return template[None]

    def __dir__():
        return sorted(set(namespace) | set(templates))

    namespace["__getattr__"], namespace["__dir__"] = __getattr__, __dir__
