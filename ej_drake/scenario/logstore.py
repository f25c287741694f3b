"""A run's log on disk, written in chunks: resident memory flat in the run's length.

A :class:`LogStore` is a folder of ``.npy`` files, one per logged field (``t``,
``q``, ``v``, ...), each appended row block by row block while the simulation runs
and readable at any time:

* :meth:`LogStore.mapped` gives a read-only ``np.memmap`` of a field (what a user
  of :class:`ej_drake.scenario.run.RunLog` sees: an ndarray that reads lazily);
* :meth:`LogStore.read` reads rows with plain file reads, so that the package's own
  passes over a long log (metrics, plots, ``run.npz``) do not map the whole file
  into the process (mapped pages count as resident memory until the kernel needs
  them back).

Each file is a valid ``.npy`` at every moment a row block has been written: its
header is rewritten with the new row count after each append, with a fixed header
length so that the data never moves.

A failed write (a full disk, a quota) raises :class:`ej_drake.errors.OutputError`
naming the file. The folder is a temporary one (``TMPDIR``, see
:func:`tempfile.mkdtemp`) unless one is given; a temporary folder is removed when
the store is garbage-collected or the process exits.
"""

from __future__ import annotations

import errno
import os
import shutil
import struct
import tempfile
import weakref
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from ej_drake.errors import OutputError

#: Bytes of every field file's .npy header (magic, version, length, padded dict):
#: room for any shape with up to 20-digit sizes, a multiple of 64 as numpy asks.
HEADER_BYTES = 128

_MAGIC = b"\x93NUMPY\x01\x00"


def _header(shape: tuple) -> bytes:
    text = "{'descr': '<f8', 'fortran_order': False, 'shape': %r, }" % (tuple(shape),)
    body = text.ljust(HEADER_BYTES - len(_MAGIC) - 2 - 1) + "\n"
    out = _MAGIC + struct.pack("<H", len(body)) + body.encode("latin1")
    assert len(out) == HEADER_BYTES, shape
    return out


def write_error(path: Path, err: OSError, what: str = "the run's log") -> OutputError:
    """An OutputError naming ``path`` for a failed write (a full disk, a quota)."""
    why = {
        errno.ENOSPC: "no space left on the device",
        errno.EDQUOT: "disk quota exceeded",
        errno.EFBIG: "file too large",
    }.get(err.errno, err.strerror or str(err))
    return OutputError(
        f"writing {what} failed: {why}",
        file=path,
        key="log",
        allowed="free space there (a long run's log streams to TMPDIR), or a shorter run",
    )


class LogStore:
    """Append-only float64 fields of one run's log, one ``.npy`` file each.

    ``columns`` maps a field name to its column count (None: a 1-D field such as
    ``t``). :meth:`append` takes one row block of every field (the same row count
    for all); :attr:`rows` counts the rows written."""

    def __init__(self, columns: Dict[str, Optional[int]], folder: Optional[Path] = None):
        self.columns = dict(columns)
        self.temporary = folder is None
        try:
            if folder is None:
                folder = Path(tempfile.mkdtemp(prefix="ej-drake-log-"))
            else:
                Path(folder).mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise write_error(Path(folder or tempfile.gettempdir()), err) from None
        self.folder = Path(folder)
        self.rows = 0
        self._files = {}
        self._maps: Dict[str, np.memmap] = {}
        for name in self.columns:
            path = self.path(name)
            try:
                f = open(path, "w+b")
                f.write(_header(self._shape(name, 0)))
                f.flush()
            except OSError as err:
                raise write_error(path, err) from None
            self._files[name] = f
        if self.temporary:
            self._finalizer = weakref.finalize(
                self, _remove, self.folder, list(self._files.values())
            )

    def path(self, name: str) -> Path:
        return self.folder / f"{name}.npy"

    def _shape(self, name: str, rows: int) -> tuple:
        c = self.columns[name]
        return (rows,) if c is None else (rows, c)

    def append(self, block: Dict[str, np.ndarray]) -> None:
        """Append one row block: ``block[name]`` of shape (k,) or (k, columns) for
        every field."""
        k = None
        for name in self.columns:
            a = np.ascontiguousarray(block[name], dtype="<f8")
            if a.shape[1:] != self._shape(name, 0)[1:] or (k is not None and len(a) != k):
                raise ValueError(f"log block {name}: shape {a.shape}, rows {k}")
            k = len(a)
        if not k:
            return
        for name in self.columns:
            f = self._files[name]
            try:
                f.seek(0, os.SEEK_END)
                f.write(np.ascontiguousarray(block[name], dtype="<f8").tobytes())
                f.seek(0)
                f.write(_header(self._shape(name, self.rows + k)))
                f.flush()
            except OSError as err:
                raise write_error(self.path(name), err) from None
        self.rows += k
        self._maps.clear()

    def mapped(self, name: str) -> np.ndarray:
        """Field ``name`` as a read-only memory map of its file (all rows so far)."""
        if name not in self._maps:
            if self.rows == 0:
                return np.zeros(self._shape(name, 0))
            self._maps[name] = np.memmap(
                self.path(name),
                dtype="<f8",
                mode="r",
                offset=HEADER_BYTES,
                shape=self._shape(name, self.rows),
            )
        return self._maps[name]

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        """Rows [start, stop) of field ``name``, read from the file (not mapped)."""
        start, stop = max(0, start), min(stop, self.rows)
        shape = self._shape(name, max(0, stop - start))
        width = 1 if len(shape) == 1 else shape[1]
        count = int(np.prod(shape))
        if count == 0:
            return np.zeros(shape)
        with open(self.path(name), "rb") as f:
            f.seek(HEADER_BYTES + 8 * width * start)
            data = np.fromfile(f, dtype="<f8", count=count)
        return data.reshape(shape)


def _remove(folder: Path, files) -> None:
    for f in files:
        try:
            f.close()
        except OSError:
            pass
    shutil.rmtree(folder, ignore_errors=True)
