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

Interruptions (issue 27): Ctrl-C (SIGINT) and, in the command, SIGTERM raise
:class:`Interrupted` (a ``KeyboardInterrupt``) wherever the run is; the staged
folder is dropped and ``FAILED`` says the run was interrupted. Moving the results
in (:func:`commit`) and writing the marker (:func:`mark_failed`) hold the signals
back until they are done (:func:`signals_deferred`), so a signal never lands
between two files; even a SIGKILL there leaves ``FAILED`` (written first) and a
manifest that lists every file that may be ours. A write that finds the disk full
(:func:`disk_full`) is reported as one line naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
import traceback
from pathlib import Path
from typing import Iterable, Optional

from ej_drake.errors import EjDrakeError, OutputError

MANIFEST = ".ej-drake-outputs.json"
FAILED = "FAILED"
#: errno values of a write that ran out of room: the disk, the quota, the file size.
DISK_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


class Interrupted(KeyboardInterrupt):
    """A signal asked the command to stop (``signum``: SIGINT or SIGTERM). Raised by
    the handlers of :func:`interrupt_on_signals`; a KeyboardInterrupt, so whatever
    cleans up after Ctrl-C cleans up after SIGTERM too."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def _interrupt(signum, frame):
    if _numba_compiling():
        _raise_after_numba_compiles(signum)
        return
    raise Interrupted(signum)


def _numba_compiling() -> bool:
    """Whether this thread holds numba's compiler lock (it compiles a kernel or loads
    one from its cache), numba being imported."""
    lock = sys.modules.get("numba.core.compiler_lock")
    return lock is not None and lock.global_compiler_lock.is_locked()


#: The signal held back until numba releases its compiler lock (None: none).
_PENDING: list = []


def _raise_after_numba_compiles(signum) -> None:
    """Hold an interruption back until numba has compiled or loaded the kernel it
    works on, then raise it. While numba holds its compiler lock, Python code runs in
    LLVM's callbacks into ctypes (llvmlite's object cache): an exception raised there
    is printed as "Exception ignored" and dropped, so the command went on as if no
    signal had come (seen once in 120 signals to ``ej-drake run``, rc 0), and CI once
    saw the interpreter abort (rc -6) on its way out after a signal in that window.
    A cache load takes milliseconds; a first compile (a new install) up to a few
    seconds per kernel."""
    if _PENDING:
        return  # the first one is raised
    import numba.core.event as ev
    from numba.core.compiler_lock import global_compiler_lock

    me = threading.get_ident()  # the main thread: signals are raised there

    class AfterCompile(ev.Listener):
        def on_start(self, event):
            pass

        def on_end(self, event):
            if threading.get_ident() != me or global_compiler_lock.is_locked():
                return  # another thread's compile, or a nested acquisition ends
            ev.unregister("numba:compiler_lock", self)
            pending = _PENDING.pop()
            raise Interrupted(pending)

    _PENDING.append(int(signum))
    ev.register("numba:compiler_lock", AfterCompile())


#: The signals a command stops on (each raises :class:`Interrupted`).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def interrupt_on_signals() -> dict:
    """Make SIGINT and SIGTERM raise :class:`Interrupted` in the main thread (the
    command does this first); returns the previous handlers ({signum: handler})."""
    return {s: signal.signal(s, _interrupt) for s in STOP_SIGNALS}


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM back while the block runs (a few renames: moving
    results in, writing a marker) and deliver the first one when it ends. Does
    nothing outside the main thread (signals reach only the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {}
    try:
        for s in STOP_SIGNALS:
            previous[s] = signal.signal(s, lambda signum, frame: caught.append(signum))
    except ValueError:  # not the main interpreter
        pass
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if caught:
        handler = previous.get(caught[0])
        if callable(handler):
            handler(caught[0], None)
        elif handler == signal.SIG_DFL and caught[0] == signal.SIGINT:
            raise KeyboardInterrupt
        elif handler == signal.SIG_DFL:
            signal.raise_signal(caught[0])


@contextlib.contextmanager
def children_ignore_sigint():
    """While processes are started in the block (a dask cluster's workers, a
    process pool's): SIGTERM waits (:func:`signals_deferred`) and SIGINT is
    ignored, which the started processes inherit, so Ctrl-C at a terminal (it
    reaches the whole process group) leaves the shutdown to this process instead of
    killing them under it, with their tracebacks. A Ctrl-C during the block itself
    is lost."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with signals_deferred():
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def interruption(err: BaseException) -> Optional[KeyboardInterrupt]:
    """The KeyboardInterrupt (or :class:`Interrupted`) ``err`` is, or was raised from
    or during (a library that turns it into its own error: pydrake interrupted while
    it initialises raises ImportError from it); None if there is none."""
    seen = 0
    while err is not None and seen < 8:
        if isinstance(err, KeyboardInterrupt):
            return err
        err = err.__cause__ or err.__context__
        seen += 1
    return None


def disk_full(err: BaseException) -> Optional[OSError]:
    """The OSError behind ``err`` (itself, or what it was raised from or during)
    whose errno says the disk (or the quota, or the file size limit) is full; None
    if there is none."""
    seen = 0
    while err is not None and seen < 8:
        if isinstance(err, OSError) and err.errno in DISK_FULL:
            return err
        if isinstance(err, EjDrakeError):
            return None
        err = err.__cause__ or err.__context__
        seen += 1
    return None


def disk_full_message(err: OSError, fallback=None) -> str:
    """``PATH: no space left on device (...)``, PATH the file that could not be
    written (the path it will have in the output folder when it was staged), else
    ``fallback`` (the output folder)."""
    path = getattr(err, "output_path", None) or err.filename or fallback or "(unknown path)"
    what = os.strerror(err.errno)
    what = what[:1].lower() + what[1:]
    return (
        f"{path}: {what} (errno {errno.errorcode.get(err.errno, err.errno)}); the "
        "run stopped, nothing half-written was kept: free space or choose another --out"
    )


_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path, durable: bool = False):
    """Yield a temporary path next to ``path`` to write the file into; when the
    block ends without an exception it is renamed over ``path`` (a reader sees the
    old file or the new one, never half of one), otherwise removed. ``durable``:
    fsync the file and its folder (it survives a power cut too)."""
    path = Path(path)
    # the extension stays last (numpy, matplotlib choose the format by it)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".part" + path.suffix, dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # as open() would create it (mkstemp: 0o600)
        yield tmp
        if durable:
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    if durable:
        _fsync_dir(path.parent)


def atomic_write_text(path, text: str, durable: bool = False) -> None:
    """Write ``text`` into ``path`` through :func:`atomic_path`."""
    with atomic_path(path, durable) as tmp:
        tmp.write_text(text)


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
    atomic_write_text(
        out / MANIFEST, json.dumps({"written_by": "ej-drake", "files": files}, indent=1)
    )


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


#: What FAILED says while the results are being moved in (it stays only if the
#: process was killed outright, SIGKILL or a power cut, in those milliseconds).
MOVING = (
    "ej-drake failed: the run was stopped while its results were being moved into "
    "this folder; the files here may mix two runs: run the command again\n"
)


def commit(tmp: Path, out: Path, scope: str = "all") -> None:
    """Move the finished results in ``tmp`` into ``out`` (module docstring) and
    remove ``tmp``. Signals wait until it is done (:func:`signals_deferred`); the
    FAILED marker :data:`MOVING` and a manifest of the old and the new files are
    written first and the marker removed last, so even a process killed outright in
    between leaves a marked folder whose files are all listed as ours."""
    with signals_deferred():
        new = _files_under(tmp)
        old = _manifest(out)
        if scope == "all":
            replaced = old
        else:
            tops = {_top(r) for r in new}
            replaced = [r for r in old if _top(r) in tops or r == FAILED]
        atomic_write_text(out / FAILED, MOVING)
        _write_manifest(out, old + new + [FAILED])
        _remove_ours(out, [r for r in replaced if r != FAILED])
        for rel in new:
            dest = out / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / rel, dest)
        shutil.rmtree(tmp, ignore_errors=True)
        kept = [r for r in old if r not in set(replaced) and r != FAILED and (out / r).is_file()]
        (out / FAILED).unlink()
        _write_manifest(out, kept + new)


def failure_text(err: BaseException) -> str:
    """What FAILED says about ``err``: one line; the traceback too for an error that
    is neither ej-drake's own, an interruption nor a full disk."""
    if interruption(err) is not None:
        signum = getattr(interruption(err), "signum", None)
        name = f" ({signal.Signals(signum).name})" if signum else ""
        return (
            f"ej-drake interrupted{name} before it finished: no result of this run "
            "was kept; run the command again\n"
        )
    full = disk_full(err)
    if full is not None:
        return f"ej-drake failed: {disk_full_message(full, getattr(full, 'output_dir', None))}\n"
    text = f"ej-drake failed: {type(err).__name__}: {' '.join(str(err).split())}\n"
    if not isinstance(err, EjDrakeError):
        text += "\n" + "".join(traceback.format_exception(type(err), err, err.__traceback__))
    return text


def mark_failed(
    out: Path,
    err: BaseException,
    entries: Optional[Iterable[str]] = None,
    keep: Optional[dict] = None,
) -> Optional[Path]:
    """After a failure: remove our earlier results (all, or those under the top-level
    ``entries``), write ``FAILED`` (the error; the traceback too for an error that is
    not ej-drake's own) and the ``keep`` files ({name: writer(path)}, e.g. the log of
    a diverged run). Returns the FAILED path (None if the folder cannot be written).
    Signals wait until it is done (:func:`signals_deferred`)."""
    with signals_deferred():
        return _mark_failed(out, err, entries, keep)


def _mark_failed(out, err, entries, keep):
    try:
        out.mkdir(parents=True, exist_ok=True)
        old = _manifest(out)
        gone = old if entries is None else [r for r in old if _top(r) in set(entries)]
        gone = [r for r in gone if r != FAILED]
        path = out / FAILED
        # the marker first (a folder without results but with FAILED is never read
        # as this run's results), then the earlier results go
        text = failure_text(err)
        try:
            _write_manifest(out, old + [FAILED])
            atomic_write_text(path, text)
        except OSError:  # a full disk: make room, remove the earlier results first
            _remove_ours(out, gone)
            atomic_write_text(path, text)
        _remove_ours(out, gone)
        written = [FAILED]
        for name, writer in (keep or {}).items():
            try:
                with atomic_path(out / name) as tmp:
                    writer(tmp)
                written.append(name)
            except Exception:  # the marker matters more than the extra
                pass
        with contextlib.suppress(OSError):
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
    {name: writer} of files to leave next to FAILED. An OSError of a full disk gets
    ``output_path``, the path in ``out`` of the file that could not be written
    (:func:`disk_full_message`), and ``output_dir``, ``out``."""
    out = check_output_dir(out, option)
    tmp = Path(tempfile.mkdtemp(prefix=".ej-drake-partial-", dir=out))
    try:
        yield tmp
    except BaseException as err:
        with signals_deferred():
            shutil.rmtree(tmp, ignore_errors=True)
            full = disk_full(err)
            if full is not None:
                _locate(full, tmp, out)
            # GeneratorExit: the with statement was left without telling us, a signal
            # that came as its block ended (before our exit code ran); we are closed
            # when the generator is collected
            why = KeyboardInterrupt() if isinstance(err, GeneratorExit) else err
            marker = mark_failed(out, why, entries, None if keep is None else keep(err))
        try:
            err.failed_marker = marker
        except AttributeError:
            pass
        raise
    # Outside the try: a signal that came while the results moved in acts once they
    # are all in (signals_deferred), and they stay: they are this run's, complete.
    commit(tmp, out, scope)


def _locate(err: OSError, tmp: Path, out: Path) -> None:
    """Set ``err.output_path`` (the failed file's path in ``out``) and ``output_dir``."""
    try:
        err.output_dir = str(out)
        name = err.filename
        if name is not None:
            try:
                err.output_path = str(out / Path(os.fsdecode(name)).relative_to(tmp))
            except ValueError:
                err.output_path = os.fsdecode(name)
    except (AttributeError, TypeError):
        pass
