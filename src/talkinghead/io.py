"""Writing files all or nothing, and checking before any work that they can be written.

:func:`atomic_output` is the one way the library writes a result file: the data go to a
temporary file with a unique name in the destination's own folder (so two runs writing the
same path never share a temporary file, and the final rename stays on one file system), which
is renamed over the destination only when writing succeeded. On any failure -- an exception,
Ctrl-C (``KeyboardInterrupt``), or ``SystemExit`` (the command line turns SIGTERM into one) --
the temporary file is removed, as are the folders it created, and the destination is left as
it was.

A process killed outright (SIGKILL, a power cut) cannot remove its temporary file. Its name
carries the host and the process id (``.NAME.HOST-PID.XXXXXXXX.tmp.EXT`` beside the output),
so the next write of the same output removes the temporaries of processes of this host that
no longer run (:func:`remove_stale_temporaries`); a live writer's, or another host's, are left.
:func:`replace_folder` does the same with its temporary folders.

:func:`check_writable` tells before the computing starts whether an output can be written: one
:class:`~talkinghead.errors.InputError` line naming the path (a parent that is a file, a folder
that cannot be written, a path that is a folder).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from talkinghead.errors import InputError

_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _existing_ancestor(path: Path) -> tuple[Path, list[Path]]:
    """The nearest existing ancestor of ``path`` and the missing folders below it (top first)."""
    missing = []
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        missing.append(parent)
        parent = parent.parent
    return parent, missing[::-1]


def check_writable(path: str | os.PathLike, what: str = "output") -> Path:
    """Check that ``path`` can be written (its missing folders created): raise
    :class:`InputError` naming it otherwise. Leaves nothing behind. Returns the path."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path}: is a folder")
    base, _ = _existing_ancestor(path)
    if not base.is_dir():
        raise InputError(f"{what} {path}: {base} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=base, prefix=".talkinghead-probe-")
    except OSError as exc:
        raise InputError(f"{what} {path}: cannot write in {base} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return path


def _owner_tag() -> str:
    """``HOST-PID`` of this process, as temporary names carry it (no dots or slashes)."""
    host = re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname()) or "host"
    return f"{host}-{os.getpid()}"


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: alive, another user's
        return True
    return True


def remove_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove the temporary files and folders that writes of ``path`` left behind when their
    process was killed outright: those named for ``path`` by :func:`atomic_output` or
    :func:`replace_folder`, from this host, whose process no longer runs. Returns what it
    removed; never raises for a file it cannot remove."""
    path = Path(path)
    pattern = re.compile(
        rf"^\.{re.escape(path.name)}\.(?:old\.)?(?P<host>[A-Za-z0-9_-]+)-(?P<pid>\d+)\."
    )
    host = _owner_tag().rsplit("-", 1)[0]
    removed = []
    try:
        candidates = list(path.parent.iterdir())
    except OSError:
        return removed
    for candidate in candidates:
        match = pattern.match(candidate.name)
        if not match or match["host"] != host or _process_alive(int(match["pid"])):
            continue
        try:
            if candidate.is_dir() and not candidate.is_symlink():
                shutil.rmtree(candidate)
            else:
                candidate.unlink()
        except OSError:
            continue
        removed.append(candidate)
    return removed


@contextmanager
def atomic_output(path: str | os.PathLike, what: str = "output") -> Iterator[Path]:
    """Context manager yielding a unique temporary path (same folder, same extension) to write
    ``path``'s contents to; on success it replaces ``path``, on any failure it is removed
    (with the folders this call created). Stale temporaries of ``path`` from killed runs are
    removed first (:func:`remove_stale_temporaries`)."""
    path = Path(path)
    base, missing = _existing_ancestor(path)
    if not base.is_dir():
        raise InputError(f"{what} {path}: {base} is a file, not a folder")
    created = []
    try:
        for folder in missing:
            folder.mkdir()
            created.append(folder)
        if not missing:
            remove_stale_temporaries(path)
        fd, name = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.{_owner_tag()}.", suffix=f".tmp{path.suffix}"
        )
    except OSError as exc:
        _remove_folders(created)
        raise InputError(f"{what} {path}: cannot write ({exc.strerror})") from None
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes it private; give it a normal file's mode
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        _remove_folders(created)
        raise


def _remove_folders(folders: list[Path]) -> None:
    for folder in reversed(folders):
        try:
            folder.rmdir()
        except OSError:
            pass


def write_text_atomic(path: str | os.PathLike, text: str, what: str = "output") -> Path:
    """Write ``text`` to ``path`` as UTF-8 (the same bytes whatever the machine's locale), all
    or nothing (:func:`atomic_output`). Returns the path."""
    with atomic_output(path, what) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_npz(path: str | os.PathLike, arrays: dict, compress: bool = True) -> Path:
    """Write ``arrays`` (name -> array) as an ``.npz`` that :func:`numpy.load` reads with
    ``allow_pickle=False`` (object arrays are refused), with fixed zip time stamps (the same
    bytes on a rerun), all or nothing. Returns the path."""
    import io as _io
    import zipfile

    import numpy as np

    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with atomic_output(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=method, allowZip64=True) as zf:
            for name, value in arrays.items():
                buffer = _io.BytesIO()
                np.lib.format.write_array(buffer, np.asarray(value), allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = method
                zf.writestr(info, buffer.getvalue())
    return Path(path)


def file_header(format_name: str, version: int, **fields) -> dict:
    """The header every versioned file of the project starts with: ``{"format": <name>,
    "version": <int>, **fields}`` (JSON-serialisable values)."""
    return {"format": format_name, "version": int(version), **fields}


def check_header(header, format_name: str, version: int, where: str, remedy: str = "") -> dict:
    """Check a versioned file's header (:func:`file_header`): raise one :class:`InputError`
    line naming ``where`` if it is not a ``format_name`` header or is of another version
    (``remedy`` says what to do then, e.g. "rebuild the model"). Returns the header."""
    if not isinstance(header, dict) or header.get("format") != format_name:
        raise InputError(f"{where}: not a {format_name} file")
    found = header.get("version")
    if found != version:
        tail = f"; {remedy}" if remedy else ""
        raise InputError(
            f"{where}: {format_name} version {found!r}, this version of talkinghead reads "
            f"version {version}{tail}"
        )
    return header


def plain_value(value, what: str = "value"):
    """``value`` as plain Python for JSON or ``torch.load(weights_only=True)``: numpy arrays
    and scalars to lists and numbers, tuples to lists, dict keys to str, objects with a
    ``to_dict()`` to their dict; :class:`InputError` naming ``what`` for anything else."""
    import numpy as np

    if hasattr(value, "to_dict") and callable(value.to_dict):
        return plain_value(value.to_dict(), what)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): plain_value(v, what) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain_value(v, what) for v in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise InputError(f"{what} {value!r} ({type(value).__name__}) is not storable")


def replace_folder(path: str | os.PathLike, build) -> Path:
    """A folder all or nothing: ``build(tmp)`` fills a fresh temporary folder beside ``path``,
    which then takes ``path``'s place (an old folder there is removed only after the swap);
    on any failure the temporary folder is removed and ``path`` left as it was."""
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(final)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.{_owner_tag()}.", dir=final.parent))
    try:
        build(tmp)
        if final.exists():
            trash = Path(
                tempfile.mkdtemp(prefix=f".{final.name}.old.{_owner_tag()}.", dir=final.parent)
            )
            os.replace(final, trash / "old")
            os.replace(tmp, final)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.replace(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final
