"""File input and output shared by every command and the report.

Reading: :func:`read_user_text` turns every fault of a user's file into one
:class:`~shakerctl.errors.InputError`.  Writing: :func:`write_atomic` for one file,
:func:`write_set` for several files that belong together (all or none), :func:`check_out_file`
and :func:`check_out_dir` to refuse an unwritable target before any work is done.  A fault while
writing (a read-only directory, a path under a file, a full disk) is an ``InputError`` naming the
path.  JSON: :func:`dumps` (NaN and inf become ``null``).
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from shakerctl.errors import InputError


def read_user_text(path: str | Path, what: str, max_bytes: int,
                   encoding: str = "utf-8") -> str:
    """The text of a user's file.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for messages ("scenario", "data").
    max_bytes
        A larger file is refused before it is read.
    encoding
        ``utf-8``, or ``utf-8-sig`` to drop a byte-order mark.

    Raises
    ------
    InputError
        The file is absent, a directory, unreadable, larger than ``max_bytes`` or not UTF-8
        (the message gives the line of the first undecodable byte).
    """
    p = Path(path)
    try:
        if p.is_dir():
            raise InputError(f"is a directory; give a {what} file", path=str(p))
        size = p.stat().st_size
        if size > max_bytes:
            raise InputError(f"{size} bytes, above the limit of {max_bytes} bytes for a {what} "
                             "file", path=str(p))
        with p.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise InputError(f"{what} file not found", path=str(p)) from None
    except OSError as exc:
        raise InputError(f"cannot read the {what} file: {exc.strerror or exc}",
                         path=str(p)) from None
    if len(data) > max_bytes:
        raise InputError(f"above the limit of {max_bytes} bytes for a {what} file", path=str(p))
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be decoded",
                         path=str(p), line=line) from None


def _write_error(exc: OSError, path: Path) -> InputError:
    reason = exc.strerror or type(exc).__name__
    if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        reason += "; nothing was written"
    return InputError(f"cannot write: {reason}", path=str(path))


def _make_dir(d: Path, what: str) -> None:
    if d.exists() and not d.is_dir():
        raise InputError(f"{what} {d}: is a file, not a directory")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{what} {d}: cannot create the directory: "
                         f"{exc.strerror or exc}") from None


def _probe(d: Path, what: str) -> None:
    """Create and remove a temporary file in ``d`` (the directory is writable)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".shakerctl-probe.", suffix=".tmp", dir=d)
    except OSError as exc:
        raise InputError(f"{what} {d}: cannot write in the directory: "
                         f"{exc.strerror or exc}") from None
    os.close(fd)
    Path(tmp).unlink(missing_ok=True)


def check_out_file(path: str | Path, what: str = "--out") -> Path:
    """Refuse, before any work, a file target that cannot be written (a directory, a path
    under a file, a read-only directory); creates the missing parent directories."""
    p = Path(path)
    if str(path) == "":
        raise InputError(f"{what}: empty value; give a file name")
    if p.is_dir():
        raise InputError(f"{what} {p}: is a directory; give a file name")
    _make_dir(p.parent, what)
    _probe(p.parent, what)
    return p


def check_out_dir(path: str | Path, what: str = "--out") -> Path:
    """Refuse, before any work, a directory target that cannot be written (an existing file,
    a path under a file, a read-only directory); creates it when missing."""
    d = Path(path)
    if str(path) == "":
        raise InputError(f"{what}: empty value; give a directory")
    _make_dir(d, what)
    _probe(d, what)
    return d


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask  # mkstemp makes 0600; give the usual file mode


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``.

    Either the old file or the complete new one exists at every instant; nothing is left
    half-written when the process dies, and a failed write leaves no temporary file.

    Raises
    ------
    InputError
        The file cannot be written (the message names the path and the reason).
    """
    p = Path(path)
    _make_dir(p.parent, "output")
    payload = data if isinstance(data, bytes) else data.encode("utf-8")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise _write_error(exc, p) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, p)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _write_error(exc, p) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold back Ctrl-C for the few renames that complete a set (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[Any] = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if caught:
            raise KeyboardInterrupt


@contextlib.contextmanager
def output_set(directory: str | Path, what: str = "--out") -> Iterator[Path]:
    """Stage files that belong together, then move them into ``directory`` as one set.

    The block writes its files (with any writer, e.g. :func:`write_atomic`) into the yielded
    temporary directory, which lies inside ``directory``.  When the block ends normally every
    staged file is renamed into ``directory``; when it raises (a full disk, an interrupt) the
    staged files are removed and ``directory`` is as it was.  Should a rename fail, the files
    already renamed are put back as they were.

    Raises
    ------
    InputError
        ``directory`` or a file in it cannot be written (the message names the final path).
    """
    d = Path(directory)
    _make_dir(d, what)
    try:
        tmpdir = Path(tempfile.mkdtemp(prefix=".shakerctl-", suffix=".tmp", dir=d))
    except OSError as exc:
        raise _write_error(exc, d) from None
    try:
        try:
            yield tmpdir
        except InputError as exc:
            if exc.path is None or not Path(exc.path).is_relative_to(tmpdir):
                raise
            final = d / Path(exc.path).relative_to(tmpdir)
            raise InputError(exc.message, path=str(final), line=exc.line, key=exc.key) from None
        except OSError as exc:
            raise _write_error(exc, d) from None
        _commit(tmpdir, d, what)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def _commit(tmpdir: Path, d: Path, what: str) -> None:
    staged = sorted(p for p in tmpdir.iterdir() if p.is_file() and not p.name.startswith("."))
    targets = [d / p.name for p in staged]
    for t in targets:
        if t.is_dir():
            raise InputError(f"{what} {t}: is a directory, where a file is to be written")
    backups: dict[Path, Path] = {}
    for n, t in enumerate(targets):
        if t.exists():
            b = tmpdir / f".old.{n}"
            with contextlib.suppress(OSError):
                os.link(t, b)
                backups[t] = b
    with _sigint_deferred():
        done: list[Path] = []
        try:
            for src, t in zip(staged, targets, strict=True):
                os.replace(src, t)
                done.append(t)
        except OSError as exc:
            for t in done:
                with contextlib.suppress(OSError):
                    if t in backups:
                        os.replace(backups[t], t)
                    else:
                        t.unlink()
            raise _write_error(exc, targets[len(done)]) from None


def write_set(directory: str | Path, files: Mapping[str, str | bytes],
              what: str = "--out") -> list[Path]:
    """Write ``files`` (name -> content) into ``directory`` as one set: all or none
    (:func:`output_set`).  Returns the paths written, in the order of ``files``."""
    with output_set(directory, what) as tmp:
        for name, data in files.items():
            write_atomic(tmp / name, data)
    return [Path(directory) / name for name in files]


def jsonable(obj: Any) -> Any:
    """Plain JSON values: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, str):
        return jsonable(obj.tolist())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj


def dumps(obj: Any) -> str:
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)
