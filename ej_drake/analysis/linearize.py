"""Linearization of continuous closed loops with Drake's ``Linearize``.

:func:`linearize_continuous` is the one place ej-drake calls
``pydrake.systems.primitives.Linearize``. It refuses, with
:class:`SampledLoopError`, any diagram whose Context has discrete or abstract
state: on a diagram with a ZeroOrderHold in a loop with continuous state Drake
fails a C++ assertion that ends the Python process (docs/pydrake_pitfalls.md),
which ``except Exception`` cannot catch. The analysis always
linearizes the continuous version of a scenario's loop (control period 0).

:func:`modal_summary` turns the state matrix into what a control engineer reads:
eigenvalues lambda, the slowest mode (largest real part), natural frequencies
abs(lambda) and damping ratios zeta = -Re(lambda) / abs(lambda).
"""

from __future__ import annotations

import dataclasses
from typing import List, Optional

import numpy as np
from pydrake.systems.primitives import Linearize


class SampledLoopError(ValueError):
    """The diagram has discrete (or abstract) state: it is not linearized."""


@dataclasses.dataclass
class LinearModel:
    """x_dot = A x + B u, y = C x + D u about an operating point (x0, u0).

    ``state_names`` label the entries of x (root-context continuous state order);
    ``residual`` is max abs(x_dot(x0, u0)) (0 at an exact equilibrium).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    state_names: List[str]
    residual: float


def _walk(system, path=""):
    """(path, leaf system) for every leaf of a (nested) Diagram, in state order."""
    name = f"{path}/{system.get_name()}" if path else system.get_name()
    if hasattr(system, "GetSystems"):
        for sub in system.GetSystems():
            yield from _walk(sub, name)
    else:
        yield name, system


def discrete_state_holders(diagram) -> List[str]:
    """Paths of the leaf systems of ``diagram`` that declare discrete or abstract state."""
    holders = []
    for path, leaf in _walk(diagram):
        if leaf.num_discrete_state_groups() > 0 or leaf.num_abstract_states() > 0:
            holders.append(path)
    return holders


def check_continuous(diagram, context) -> None:
    """Raise :class:`SampledLoopError` unless ``context`` holds continuous state only.

    Called before any ``Linearize``: Drake's Linearize of a loop that mixes a
    ZeroOrderHold with continuous state ends the process (not an exception).
    """
    if context.num_discrete_state_groups() == 0 and context.num_abstract_states() == 0:
        return
    holders = discrete_state_holders(diagram) or ["(unknown subsystem)"]
    raise SampledLoopError(
        f"diagram '{diagram.get_name()}' has discrete/abstract state in "
        f"{', '.join(holders)}; the analysis linearizes continuous loops only "
        "(build the scenario with control_period=0; Drake's Linearize of a sampled "
        "loop with continuous state ends the process)"
    )


def continuous_state_names(diagram) -> List[str]:
    """A label for every entry of the root continuous state (leaf order).

    MultibodyPlant states use Drake's state names; other leaves ``leaf[i]``.
    """
    names: List[str] = []
    for path, leaf in _walk(diagram):
        nc = leaf.num_continuous_states()
        if nc == 0:
            continue
        leaf_name = path.rsplit("/", 1)[-1]
        if hasattr(leaf, "GetStateNames") and hasattr(leaf, "num_multibody_states"):
            names += [f"{leaf_name}:{s}" for s in leaf.GetStateNames(False)][:nc]
        elif leaf_name == "motor_side" and nc % 2 == 0:
            k = nc // 2
            names += [f"motor_side:theta[{i}]" for i in range(k)]
            names += [f"motor_side:theta_dot[{i}]" for i in range(k)]
        else:
            names += [f"{leaf_name}[{i}]" for i in range(nc)]
    return names


def linearize_continuous(
    diagram,
    context,
    input_port: Optional[str] = None,
    output_port: Optional[str] = None,
) -> LinearModel:
    """Drake's ``Linearize`` of a continuous diagram at ``context``.

    Args:
        diagram: a Diagram with continuous state only (else SampledLoopError,
            raised before Drake is called).
        context: the operating point (state, time, fixed input values). An
            exported input named ``input_port`` without a value is fixed at 0.
        input_port, output_port: names of the diagram's exported ports (None:
            no input / no output; B, C, D are then empty).
    """
    check_continuous(diagram, context)
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection

    if input_port is not None:
        port = diagram.GetInputPort(input_port)
        if not port.HasValue(context):
            port.FixValue(context, np.zeros(port.size()))
        in_sel = port.get_index()
        u0 = np.asarray(port.Eval(context), float).copy()
    else:
        in_sel = InputPortSelection.kNoInput
        u0 = np.zeros(0)
    out_sel = (
        OutputPortSelection.kNoOutput
        if output_port is None
        else diagram.GetOutputPort(output_port).get_index()
    )
    xdot = diagram.EvalTimeDerivatives(context).CopyToVector()
    lin = Linearize(diagram, context, in_sel, out_sel, equilibrium_check_tolerance=np.inf)
    x0 = context.get_continuous_state_vector().CopyToVector()
    names = continuous_state_names(diagram)
    if len(names) != x0.size:
        names = [f"x[{i}]" for i in range(x0.size)]
    return LinearModel(
        A=np.array(lin.A()),
        B=np.array(lin.B()),
        C=np.array(lin.C()),
        D=np.array(lin.D()),
        x0=x0,
        u0=u0,
        state_names=names,
        residual=float(np.max(np.abs(xdot))) if xdot.size else 0.0,
    )


def refine_equilibrium(diagram, context, iterations: int = 10, tol: float = 1e-10) -> float:
    """Newton steps x <- x - A^+ x_dot on the continuous state of ``context`` until
    max abs(x_dot) <= tol * (1 + max abs(x)); returns the final max abs(x_dot).

    For loops whose equilibrium is not exactly the plant's static equilibrium at
    q_d (e.g. a controller that leaves a steady-state offset).
    """
    check_continuous(diagram, context)
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection

    res = np.inf
    for _ in range(iterations + 1):
        # Set the state through the Context each time: writes through a kept
        # mutable reference do not invalidate Drake's caches.
        x = context.get_continuous_state_vector().CopyToVector()
        xdot = diagram.EvalTimeDerivatives(context).CopyToVector()
        res = float(np.max(np.abs(xdot))) if xdot.size else 0.0
        if res <= tol * (1.0 + float(np.max(np.abs(x)))):
            break
        A = np.array(
            Linearize(
                diagram,
                context,
                InputPortSelection.kNoInput,
                OutputPortSelection.kNoOutput,
                equilibrium_check_tolerance=np.inf,
            ).A()
        )
        step = np.linalg.lstsq(A, xdot, rcond=None)[0]
        context.SetContinuousState(x - step)
    return res


@dataclasses.dataclass
class ModalSummary:
    """Eigenstructure of A, sorted slowest first (largest real part first)."""

    eigenvalues: np.ndarray  # complex (n,)
    natural_frequencies: np.ndarray  # |lambda| (rad/s)
    damping_ratios: np.ndarray  # -Re(lambda)/|lambda| (1 for lambda = 0 is undefined: nan)
    hurwitz: bool
    slowest: complex
    slowest_states: List[str]  # states dominating the slowest mode's eigenvector

    def to_json(self) -> dict:
        return {
            "hurwitz": bool(self.hurwitz),
            "slowest_eigenvalue": {
                "real": float(self.slowest.real),
                "imag": float(self.slowest.imag),
            },
            "slowest_mode_states": self.slowest_states,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "natural_frequencies": [float(w) for w in self.natural_frequencies],
            "damping_ratios": [None if np.isnan(z) else float(z) for z in self.damping_ratios],
            "min_damping_ratio": _nanmin(self.damping_ratios),
        }


def _nanmin(a) -> Optional[float]:
    a = np.asarray(a, float)
    return None if a.size == 0 or np.all(np.isnan(a)) else float(np.nanmin(a))


def modal_summary(A: np.ndarray, state_names: Optional[List[str]] = None, tol: float = 0.0):
    """Eigenvalues, slowest mode and damping ratios of ``A``.

    Hurwitz means every Re(lambda) < -tol (tol = 0: strictly negative).
    """
    A = np.asarray(A, float)
    if A.size == 0:
        return ModalSummary(
            np.zeros(0, complex), np.zeros(0), np.zeros(0), True, complex(np.nan), []
        )
    lam, vec = np.linalg.eig(A)
    order = np.lexsort((np.abs(lam.imag), -lam.real))
    lam, vec = lam[order], vec[:, order]
    wn = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -lam.real / np.where(wn > 0, wn, 1.0), np.nan)
    names = state_names or [f"x[{i}]" for i in range(A.shape[0])]
    v = np.abs(vec[:, 0])
    top = [names[i] for i in np.argsort(-v)[:3] if v[i] > 0.1 * v.max()]
    return ModalSummary(
        eigenvalues=lam,
        natural_frequencies=wn,
        damping_ratios=zeta,
        hurwitz=bool(np.all(lam.real < -tol)),
        slowest=complex(lam[0]),
        slowest_states=top,
    )
