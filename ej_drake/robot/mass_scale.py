"""A robot model with every link's mass and rotational inertia scaled.

Drake's Python bindings cannot change a body's default spatial inertia once the
model is parsed, so :func:`scaled_model_text` scales the numbers in the model file
itself (URDF ``<inertial>``: ``<mass value>`` and the six ``<inertia>``
attributes; SDFormat ``<inertial>``: ``<mass>`` and ``<inertia><ixx>...``)
and returns the text for ``Parser.AddModelsFromString``. The centres of mass
stay where they are: the whole spatial inertia of each link is multiplied by
the factor. Relative mesh references are made absolute (the text no longer
lives beside the file); namespace prefixes such as ``drake:`` are kept.

Used by :func:`ej_drake.robot.load.add_robot` when ``RobotSpec.mass_scale`` is
not 1 (a controller model that is wrong by a known factor, for robustness
sweeps); motor (rotor) inertias are not link inertias and are not scaled.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from pathlib import Path

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _fmt(x: float) -> str:
    return repr(float(x))


def _namespaces(text: str) -> dict:
    """prefix -> uri of every namespace declared in the document."""
    found = {}
    for _, (prefix, uri) in ET.iterparse(io.StringIO(text), events=("start-ns",)):
        found[prefix] = uri
    return found


def _absolute(ref: str, directory: Path) -> str:
    if "://" in ref or ref.startswith("/") or not ref.strip():
        return ref
    return str((directory / ref.strip()).resolve())


def scaled_model_text(path: Path, factor: float) -> tuple:
    """(text, file type "urdf" | "sdf") of the model file at ``path`` with every
    ``<inertial>`` mass and inertia times ``factor`` (finite, > 0)."""
    if not (factor > 0 and factor < float("inf")):
        raise ValueError(f"mass_scale must be finite and > 0, got {factor}")
    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    if kind not in ("urdf", "sdf"):
        raise ValueError(f"{path}: mass_scale needs a .urdf or .sdf model, got '{path.name}'")
    text = path.read_text()
    for prefix, uri in _namespaces(text).items():
        ET.register_namespace(prefix, uri)
    root = ET.fromstring(text)
    count = 0
    for inertial in root.iter("inertial"):
        mass = inertial.find("mass")
        inertia = inertial.find("inertia")
        if kind == "urdf":
            if mass is not None and "value" in mass.attrib:
                mass.set("value", _fmt(factor * float(mass.get("value"))))
                count += 1
            if inertia is not None:
                for key in _INERTIA_KEYS:
                    if key in inertia.attrib:
                        inertia.set(key, _fmt(factor * float(inertia.get(key))))
        else:
            if mass is not None and mass.text:
                mass.text = _fmt(factor * float(mass.text))
                count += 1
            if inertia is not None:
                for key in _INERTIA_KEYS:
                    el = inertia.find(key)
                    if el is not None and el.text:
                        el.text = _fmt(factor * float(el.text))
    if count == 0:
        raise ValueError(
            f"{path}: mass_scale {factor:g} given but the model has no <inertial> masses to scale"
        )
    for mesh in root.iter("mesh"):  # URDF
        if "filename" in mesh.attrib:
            mesh.set("filename", _absolute(mesh.get("filename"), path.parent))
    for uri in root.iter("uri"):  # SDFormat
        if uri.text:
            uri.text = _absolute(uri.text, path.parent)
    return ET.tostring(root, encoding="unicode"), kind
