"""Physical sanity of a robot model, checked before and after Drake parses it.

Drake's parser only warns about a negative mass or an inertia that is not positive
definite and then simulates something else; a link without mass or inertia makes
the mass matrix singular and the simulation fail far from the cause. This module
refuses such models with a :class:`ej_drake.errors.RobotError` that names the
model file and the link:

* :func:`check_inertials` reads every ``<inertial>`` of a URDF or SDFormat file:
  the mass finite and >= 0, the rotational inertia finite with principal moments
  >= 0 that satisfy the triangle inequality (I_1 + I_2 >= I_3 for every ordering,
  the condition for a real mass distribution).
* :func:`parse_error` turns a Drake parser error ("FILE:LINE: error: ...") into one
  located line (file, the joint or link it names, the line).
* :func:`check_mass_matrix`: after Finalize, the robot's mass matrix M(q) at the
  default configuration is positive definite; if it is not, the link moved by the
  offending joint is named (it has no mass or inertia along the joint).
* :func:`free_bodies`: bodies not attached by any joint, which Drake would give a
  6-DoF floating joint at Finalize (a quaternion: nq != nv). ej-drake's dynamics
  core and plant support fixed-base trees only, so the loader refuses them.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import List

import numpy as np

from ej_drake.errors import RobotError

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Relative tolerance of the triangle inequality and of the smallest principal moment.
TOLERANCE = 1e-9


def _number(text, file, key):
    try:
        return float(str(text).strip())
    except (TypeError, ValueError):
        raise RobotError(f"not a number: {text!r}", file=file, key=key) from None


def _inertials(root, kind):
    """(link name, mass text or None, {ixx: text, ...}) of every link's <inertial>."""
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        if kind == "urdf":
            m = inertial.find("mass")
            mass = None if m is None else m.get("value")
            i = inertial.find("inertia")
            moments = {} if i is None else {k: i.get(k, "0") for k in _INERTIA_KEYS}
        else:
            m = inertial.find("mass")
            mass = None if m is None else m.text
            i = inertial.find("inertia")
            moments = (
                {}
                if i is None
                else {k: (i.find(k).text if i.find(k) is not None else "0") for k in _INERTIA_KEYS}
            )
        yield name, mass, moments


def check_inertials(path: Path) -> None:
    """Refuse a model file whose links have a mass that is negative or not finite,
    or a rotational inertia that no real body has (module docstring)."""
    path = Path(path)
    kind = "sdf" if path.suffix.lower() in (".sdf", ".sdformat") else "urdf"
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise RobotError(
            f"line {err.position[0]}: not valid XML ({err})", file=path, key="model"
        ) from None
    for name, mass_text, moments in _inertials(root, kind):
        key = f"links.{name}"
        if mass_text is not None:
            mass = _number(mass_text, path, f"{key}.mass")
            if not (math.isfinite(mass) and mass >= 0):
                raise RobotError(
                    f"got {mass!r}", file=path, key=f"{key}.mass", allowed="finite and >= 0, in kg"
                )
        if not moments:
            continue
        v = {k: _number(t, path, f"{key}.inertia.{k}") for k, t in moments.items()}
        if not all(math.isfinite(x) for x in v.values()):
            raise RobotError(
                f"non-finite entries {v}", file=path, key=f"{key}.inertia", allowed="finite"
            )
        inertia = np.array(
            [
                [v["ixx"], v["ixy"], v["ixz"]],
                [v["ixy"], v["iyy"], v["iyz"]],
                [v["ixz"], v["iyz"], v["izz"]],
            ]
        )
        lam = np.sort(np.linalg.eigvalsh(inertia))
        scale = max(float(np.abs(lam).max()), 1e-300)
        shown = ", ".join(f"{x:.4g}" for x in lam)
        if lam[0] < -TOLERANCE * scale:
            raise RobotError(
                f"principal moments {shown}: one is negative",
                file=path,
                key=f"{key}.inertia",
                allowed="positive semi-definite, in kg m^2",
            )
        if lam[0] + lam[1] < lam[2] * (1 - TOLERANCE) - TOLERANCE * scale:
            raise RobotError(
                f"principal moments {shown} violate the triangle inequality "
                f"({lam[0]:.4g} + {lam[1]:.4g} < {lam[2]:.4g})",
                file=path,
                key=f"{key}.inertia",
                allowed="I1 + I2 >= I3, as every real body has",
            )


_DRAKE_LOCATION = re.compile(r"^(?P<file>[^\s:]+):(?P<line>\d+): (?:error|warning): ")


def parse_error(err: Exception, path: Path) -> RobotError:
    """A RobotError for Drake's parser error ``err`` on the model file ``path``:
    the message without Drake's "FILE:LINE: error:" prefix, keyed by the joint or
    link it names (else by the line)."""
    text = " ".join(str(err).split())
    line = None
    m = _DRAKE_LOCATION.match(text)
    if m:
        line, text = m.group("line"), text[m.end() :]
    named = re.search(r"\b(Joint|joint|Link|link|Body|body) '([^']+)'", text)
    if named:
        kind = "joints" if named.group(1).lower() == "joint" else "links"
        key = f"{kind}.{named.group(2)}"
    else:
        key = f"line {line}" if line else "model"
    if line and named:
        text = f"line {line}: {text}"
    return RobotError(f"Drake cannot load the model: {text}", file=path, key=key)


def free_bodies(plant, instance) -> List[str]:
    """Names of the bodies of ``instance`` that no joint attaches (before Finalize):
    Drake would give each a floating joint."""
    attached = {
        int(plant.get_joint(j).child_body().index()) for j in plant.GetJointIndices(instance)
    }
    world = int(plant.world_body().index())
    return [
        plant.get_body(b).name()
        for b in plant.GetBodyIndices(instance)
        if int(b) not in attached and int(b) != world
    ]


def check_mass_matrix(plant, layout, model_path: Path) -> None:
    """Refuse a finalized plant whose robot mass matrix (rows ``layout.v_start``) is
    not positive definite at the default configuration; names the link the joint
    of the weakest direction moves."""
    context = plant.CreateDefaultContext()
    M = plant.CalcMassMatrix(context)
    idx = np.asarray(layout.v_start, int)
    if idx.size == 0:
        return
    Mr = M[np.ix_(idx, idx)]
    lam, vec = np.linalg.eigh(0.5 * (Mr + Mr.T))
    scale = max(float(np.abs(np.diag(Mr)).max()), 1.0)
    if lam[0] > 1e-12 * scale:
        return
    j = int(np.argmax(np.abs(vec[:, 0])))
    joint = plant.GetJointByName(layout.names[j])
    link = joint.child_body().name()
    raise RobotError(
        f"the mass matrix is singular (smallest eigenvalue {lam[0]:.3g}) along joint "
        f"'{layout.names[j]}': the links it moves have no mass or inertia about its axis",
        file=model_path,
        key=f"links.{link}.mass",
        allowed="a mass > 0 and an inertia about the joint axis on every moving link",
    )
