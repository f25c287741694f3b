"""ej-drake's exceptions: bad input names its file and key; a diverging run says when.

* :class:`ScenarioError` (a ``ValueError``): input that cannot be used. ``file`` is
  the scenario, robot, model or sweep file (or an output path), ``key`` the dotted
  key in it (``controller.kp``, ``simulator.max_step_size``, ``joints.j2.mass``);
  ``str(err)`` is the one line the CLI prints: ``FILE: KEY: what is wrong (what is
  allowed)``. :meth:`ScenarioError.located` adds the file and a key prefix on the
  way out of a nested loader, so a check deep down does not need to know where its
  value came from.
* :class:`ConfigError` (typed YAML: unknown key, wrong type, bad YAML),
  :class:`RobotError` (robot spec or model), :class:`MissingFileError` (also a
  ``FileNotFoundError``) and :class:`OutputError` (an output folder that cannot be
  written) are ScenarioErrors.
* :class:`PluginError` (a ``TypeError``): :func:`ej_drake.register_controller`
  refused a controller of a user's (a config field the scenario loader cannot read,
  a field without a default, a builder that is not callable, a taken tag); a
  programming error of the plugin, named by its class and field.
* :class:`SimulationDiverged`: a run left its bounds (state norm, NaN, step size,
  step count); it names the simulated time and the largest state entries and keeps
  the log up to there.

The library raises these, never ``SystemExit``; the CLI turns them into exit code 2
and anything else into exit code 3 (``ej_drake.cli.main``).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple


class EjDrakeError(Exception):
    """Base class of ej-drake's own errors."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class ScenarioError(EjDrakeError, ValueError):
    """Bad input, located by file and dotted key (module docstring)."""

    def __init__(
        self, message: str, file=None, key: Optional[str] = None, allowed: Optional[str] = None
    ):
        super().__init__(message)
        self.message = _one_line(message)
        self.file = None if file is None else str(file)
        self.key = key or None
        self.allowed = allowed

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.key) if p]
        text = self.message
        if self.allowed and f"({self.allowed})" not in text:
            text += f" ({self.allowed})"
        return ": ".join(parts + [text])

    def located(self, file=None, prefix: Optional[str] = None) -> "ScenarioError":
        """A copy with ``file`` set and ``prefix`` put before the key; an error that
        names a file already (a nested file: a robot's model, a data file) is kept."""
        if self.file is not None:
            return self
        key = self.key
        if prefix:
            key = (
                prefix if not key else (key if key.startswith(prefix + ".") else f"{prefix}.{key}")
            )
        err = type(self)(self.message, None if file is None else str(file), key, self.allowed)
        err.__cause__ = self.__cause__ or self
        return err


def located(err: BaseException, file=None, key: Optional[str] = None) -> ScenarioError:
    """``err`` as a ScenarioError with the file and the key prefix: a ScenarioError is
    :meth:`ScenarioError.located`; a plain ValueError becomes one (its message kept)."""
    if isinstance(err, ScenarioError):
        return err.located(file, key)
    msg = str(err)
    if file is not None and msg.startswith(f"{file}: "):  # an older message named the file
        msg = msg[len(f"{file}: ") :]
    new = ScenarioError(msg, file, key)
    new.__cause__ = err
    return new


class ConfigError(ScenarioError):
    """A configuration file does not match its schema (names file and key)."""


class RobotError(ScenarioError):
    """A robot spec or its model file cannot be used (names file and key)."""


class MissingFileError(ScenarioError, FileNotFoundError):
    """A file the input names does not exist (``file`` is the file that names it,
    ``key`` the entry; the message names the missing one)."""


class OutputError(ScenarioError):
    """An output path cannot be written (``file`` is the path, ``key`` the option)."""


class PluginError(EjDrakeError, TypeError):
    """:func:`ej_drake.register_controller` refused a controller (one line naming the
    config class, the field and what works).

    A programming error in the plugin's Python, found when it registers, before any
    scenario file is read: hence a ``TypeError`` (the config type or the builder is
    not one the loader can use) and not a :class:`ScenarioError`, whose ``file`` and
    ``key`` point into a user's input file. It is an :class:`EjDrakeError`, so the
    command line reports a refused entry-point plugin as one line with exit code 2
    (the user's plugin is wrong, not ej-drake), not as an internal error."""


class TagTakenError(PluginError, ValueError):
    """The config class's name (its YAML tag) is taken by another registered class;
    also a ``ValueError``, as before there was a PluginError."""


class SimulationDiverged(EjDrakeError):
    """A simulation left its bounds (see ej_drake.scenario.run.Guard).

    Attributes: ``time`` (s, simulated), ``reason``, ``entries`` [(state name,
    value)] (largest in magnitude first), ``log`` (a RunLog up to the last logged
    sample, or None), ``file`` (the scenario file, if known)."""

    def __init__(
        self,
        time: float,
        reason: str,
        entries: Sequence[Tuple[str, float]] = (),
        log=None,
        file=None,
        key: str = "divergence",
    ):
        self.time, self.reason, self.entries, self.log = float(time), reason, list(entries), log
        self.file = None if file is None else str(file)
        self.key = key
        shown = ", ".join(
            f"{n} = {v:.3g}" if math.isfinite(v) else f"{n} = {v}" for n, v in self.entries[:4]
        )
        where = ": ".join(p for p in (self.file, key) if p)
        super().__init__(
            _one_line(
                f"{where}: the run diverged at t = {self.time:.6g} s: {reason}"
                + (f"; largest state entries: {shown}" if shown else "")
                + " (the scenario's divergence entry sets the bounds)"
            )
        )
