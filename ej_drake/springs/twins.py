"""One formula, two callers: a generic function and its numba-compiled twin.

A physics term of the transmission (spring torque, stiffness, spring damping,
friction, the cubic inverse) is written once, as a plain Python function of
scalars using only arithmetic and numpy's elementwise functions (``np.tanh``,
``np.sqrt``, ...). That one source serves every scalar type:

* generic path: the function itself, called on floats, float arrays, pydrake
  ``AutoDiffXd`` (numpy's ufuncs call its ``tanh``/``sqrt`` methods), object arrays
  of ``AutoDiffXd`` and, for formulas that use :func:`tanh` of this module,
  ``symbolic.Expression`` (the discrete plant's Coulomb ``SymbolicVectorSystem``);
* compiled path: :func:`compiled` of the same function (``njit(cache=True)``),
  named with the suffix ``_nb``, which the numba kernels call (numba compiles
  ``np.tanh`` and the arithmetic on float64 to the same machine code as if the
  term were written in the kernel).

So ``smoothed_friction`` and ``smoothed_friction_nb`` cannot disagree: they are
the same Python source. Caveat of numba's on-disk cache: a kernel's cache entry is
keyed on the kernel's own file, not on the files of the functions it calls, so
after editing a formula here clear the ``__pycache__`` folders (or touch the
kernel files) before trusting a timing or a cached run; the tests compare every
kernel with its generic path and catch a stale cache.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import overload
from pydrake import symbolic

__all__ = ["compiled", "tanh"]

_SYMBOLIC = (symbolic.Expression, symbolic.Variable)


def tanh(x):
    """tanh chosen by scalar type: ``pydrake.symbolic.tanh`` for an Expression or a
    Variable, else ``np.tanh`` (float, arrays, AutoDiffXd); in numba, ``np.tanh``.
    (numpy's ufunc on an Expression works too, but can report a stale
    floating-point flag as a RuntimeWarning.)"""
    if isinstance(x, _SYMBOLIC):
        return symbolic.tanh(x)
    return np.tanh(x)


@overload(tanh)
def _tanh_numba(x):
    return lambda x: np.tanh(x)


def compiled(fn):
    """The numba twin (``njit(cache=True)``) of a generic formula ``fn`` (module
    docstring); ``fn`` itself is left unchanged for the generic path."""
    return njit(cache=True)(fn)
