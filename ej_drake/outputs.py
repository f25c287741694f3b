"""Output folders that never hold stale or half-written results.

A command writes into a temporary folder next to ``--out``; only when it has
finished are the files moved into ``--out`` (:func:`staged_output`). A run that
fails leaves a ``FAILED`` file with the error (and, for an unexpected error, the
traceback) instead of results, and removes the results an earlier run of ours left
there, so nothing in the folder looks like this run's output. Which files are ours
is recorded in ``.ej-drake-outputs.json`` (the manifest): files the user put into
the folder are never touched.

Two scopes: ``"all"`` (``ej-drake run``, ``check``): the new results replace every
earlier result of ours in the folder. ``"entries"`` (``ej-drake reproduce``, whose
folder gathers several papers' runs): only the top-level entries this run writes
(``keppler/``, ``claims.json``, ``report.md``, ...) replace earlier ones; another
paper's folder from an earlier run stays.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import traceback
from pathlib import Path
from typing import Iterable, Optional

from ej_drake.errors import EjDrakeError, OutputError

MANIFEST = ".ej-drake-outputs.json"
FAILED = "FAILED"


def check_output_dir(out, option: str = "--out") -> Path:
    """``out`` as a Path if it can be an output folder: not an existing file, not
    below a file, and creatable or writable. Raises OutputError (file = the path,
    key = ``option``) otherwise."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(
            "is a file, not a folder", file=out, key=option, allowed="a folder, new or existing"
        )
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(
            f"the path goes through the file '{probe}'",
            file=out,
            key=option,
            allowed="a folder whose parents are folders",
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".ej-drake-probe-"):
            pass
    except OSError as err:
        raise OutputError(
            f"cannot write there: {err.strerror or err}",
            file=out,
            key=option,
            allowed="a folder you can write to",
        ) from None
    return out


def _manifest(out: Path) -> list:
    try:
        data = json.loads((out / MANIFEST).read_text())
        return [str(p) for p in data.get("files", [])]
    except (OSError, ValueError, AttributeError):
        return []


def _write_manifest(out: Path, files: Iterable[str]) -> None:
    files = sorted(set(files))
    (out / MANIFEST).write_text(json.dumps({"written_by": "ej-drake", "files": files}, indent=1))


def _files_under(root: Path) -> list:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def _remove_ours(out: Path, files: Iterable[str]) -> None:
    """Delete the listed files (ours, from the manifest) and the folders they leave empty."""
    for rel in files:
        path = out / rel
        if path.is_file() or path.is_symlink():
            path.unlink()
        parent = path.parent
        while parent != out and parent.is_dir() and not any(parent.iterdir()):
            parent.rmdir()
            parent = parent.parent


def _top(rel: str) -> str:
    return Path(rel).parts[0]


def commit(tmp: Path, out: Path, scope: str = "all") -> None:
    """Move the finished results in ``tmp`` into ``out`` (module docstring) and
    remove ``tmp``."""
    new = _files_under(tmp)
    old = _manifest(out)
    if scope == "all":
        replaced = old
    else:
        tops = {_top(r) for r in new}
        replaced = [r for r in old if _top(r) in tops or r == FAILED]
    _remove_ours(out, replaced + [FAILED])
    for rel in new:
        dest = out / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / rel, dest)
    shutil.rmtree(tmp, ignore_errors=True)
    kept = [r for r in old if r not in set(replaced) and (out / r).is_file()]
    _write_manifest(out, kept + new)


def mark_failed(
    out: Path,
    err: BaseException,
    entries: Optional[Iterable[str]] = None,
    keep: Optional[dict] = None,
) -> Optional[Path]:
    """After a failure: remove our earlier results (all, or those under the top-level
    ``entries``), write ``FAILED`` (the error; the traceback too for an error that is
    not ej-drake's own) and the ``keep`` files ({name: writer(path)}, e.g. the log of
    a diverged run). Returns the FAILED path (None if the folder cannot be written)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        old = _manifest(out)
        gone = old if entries is None else [r for r in old if _top(r) in set(entries)]
        _remove_ours(out, gone)
        text = f"ej-drake failed: {type(err).__name__}: {' '.join(str(err).split())}\n"
        if not isinstance(err, EjDrakeError):
            text += "\n" + "".join(traceback.format_exception(type(err), err, err.__traceback__))
        path = out / FAILED
        path.write_text(text)
        written = [FAILED]
        for name, writer in (keep or {}).items():
            try:
                writer(out / name)
                written.append(name)
            except Exception:  # the marker matters more than the extra
                pass
        _write_manifest(out, [r for r in old if r not in set(gone)] + written)
        return path
    except OSError:
        return None


@contextlib.contextmanager
def staged_output(
    out,
    option: str = "--out",
    scope: str = "all",
    entries: Optional[Iterable[str]] = None,
    keep=None,
):
    """Yield a temporary folder to write the results into; on success move them into
    ``out`` (:func:`commit`), on any exception :func:`mark_failed` and re-raise (the
    exception gets ``failed_marker``, the FAILED path). ``keep(err)`` may return
    {name: writer} of files to leave next to FAILED."""
    out = check_output_dir(out, option)
    tmp = Path(tempfile.mkdtemp(prefix=".ej-drake-partial-", dir=out))
    try:
        yield tmp
    except BaseException as err:
        shutil.rmtree(tmp, ignore_errors=True)
        marker = mark_failed(out, err, entries, None if keep is None else keep(err))
        try:
            err.failed_marker = marker
        except AttributeError:
            pass
        raise
    commit(tmp, out, scope)
