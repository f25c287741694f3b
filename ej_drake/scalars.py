"""Scalar types every ej-drake system supports (docs/scalars.md).

Systems are ``TemplateSystem``s over float and AutoDiffXd only, so that
``Linearize`` and ``ToAutoDiffXd()`` work. Leaving Expression out keeps Drake
from probing feedthrough symbolically through code that is not symbolic (our
springs and the numba dynamics core); feedthrough is declared explicitly with
``prerequisites_of_calc`` instead. Use::

    @TemplateSystem.define("Name_", T_list=SCALARS)
"""

from pydrake.autodiffutils import AutoDiffXd

#: The scalar types of every ej-drake TemplateSystem: float and AutoDiffXd.
SCALARS = [float, AutoDiffXd]
