"""Where results go, and how: plain names, atomic files, one run per output folder.

- **Plain names.** A design's or sweep's ``name`` becomes a folder under ``results/``:
  it must be a plain name (letters, digits, ``_ - .``; no path separator, no ``..``,
  not absolute, not hidden), so that no command writes outside its output folder
  (:func:`plain_name`).
- **Atomic files.** Every result file is written to a temporary file beside it and
  renamed over it (:func:`write_text`, :func:`write_csv`, :func:`write_figure`): a
  reader never sees half a file, and a run killed mid-write leaves the previous version.
- **One run per folder.** A command that writes an output folder holds an operating-
  system lock on it for the whole run (:class:`OutputLock`, ``fcntl.flock`` on
  ``<folder>/.workbench.lock``, released by the kernel when the holder dies, so a killed
  run never leaves a stale lock); a second run on the same folder is refused with the
  holder named (pid, host, command, since when). The worker processes of one run write
  under their parent's lock.
- **What every result file carries.** :func:`write_json` writes JSON
  (:func:`workbench.jsonsafe.json_text`), :func:`save_figure` a PNG at 130 dpi, and
  :func:`versions` names the package versions a result depends on.

This is the ground floor of writing results: it imports nothing of the workbench but
:mod:`workbench.errors` and :mod:`workbench.jsonsafe` (which imports only NumPy).
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import platform
import re
import socket
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from workbench.errors import InputError
from workbench.jsonsafe import json_text

__all__ = [
    "plain_name",
    "safe_stem",
    "write_text",
    "write_bytes",
    "write_csv",
    "write_figure",
    "write_json",
    "save_figure",
    "versions",
    "OutputLock",
    "check_writable",
    "install_text",
    "LOCK_NAME",
]

LOCK_NAME = ".workbench.lock"
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}")


def plain_name(name: Any, key: str = "name", source: str = "") -> str:
    """``name`` if it is a plain name (a folder name under ``results/``), else refused.

    Parameters
    ----------
    name : Any
        The name to check (a design's or sweep's ``name``).
    key : str
        What the name is, for the message (e.g. ``"name"``).
    source : str
        Where it was read (a file), for the message; empty if unknown.

    Returns
    -------
    str
        ``name``, unchanged.

    Raises
    ------
    InputError
        Naming ``key``: a path separator, ``..``, an absolute path, a hidden name, an empty
        or over-long name, or characters other than letters, digits, ``_ - .``.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
        raise InputError(
            f"{key}: {name!r} is not a plain name; expected letters, digits, '_', '-' and '.' "
            "(no path separator, no '..', not absolute, at most 128 characters), "
            "e.g. 'seat_x_AT1x'",
            source,
        )
    return name


def safe_stem(stem: str) -> str:
    """A file's stem made a plain name (other characters as ``_``), for a default name.

    Parameters
    ----------
    stem : str
        A file's stem (its name without the suffix).

    Returns
    -------
    str
        A plain name (:func:`plain_name` accepts it), at most 128 characters.
    """
    text = re.sub(r"[^A-Za-z0-9_.-]", "_", stem).replace("..", "_")
    text = text.lstrip(".-") or "design"
    return text[:128]


def write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (a temporary file beside it, then a rename).

    Parameters
    ----------
    path : Path
        The file to write (its folder must exist).
    data : bytes
        Its content.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path: Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : Path
        The file to write (its folder must exist).
    text : str
        Its content.

    Returns
    -------
    Path
        ``path``.
    """
    return write_bytes(path, text.encode("utf-8"))


def write_csv(frame: Any, path: Path, **kwargs: Any) -> Path:
    """Write a pandas frame as CSV atomically (``index=False`` unless given).

    Parameters
    ----------
    frame : pandas.DataFrame
        The table.
    path : Path
        The file to write (its folder must exist).
    **kwargs : Any
        Passed to ``DataFrame.to_csv``.

    Returns
    -------
    Path
        ``path``.
    """
    kwargs.setdefault("index", False)
    return write_text(path, frame.to_csv(**kwargs))


def write_figure(fig: Any, path: Path, dpi: int = 130) -> Path:
    """Save a matplotlib figure atomically (the format from ``path``'s suffix).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (left open).
    path : Path
        The file to write (its folder must exist); ``.png`` unless another suffix.
    dpi : int
        Resolution, dots per inch.

    Returns
    -------
    Path
        ``path``.
    """
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png")
    return write_bytes(path, buf.getvalue())


def save_figure(fig: Any, path: Path) -> None:
    """Write a figure as PNG (130 dpi) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (closed afterwards).
    path : Path
        The file to write (its folder must exist).
    """
    # pyplot is heavy and picks a backend: imported only here, where a figure (made
    # through pyplot by workbench.plots, so already imported) is saved
    import matplotlib.pyplot as plt

    write_figure(fig, path, dpi=130)
    plt.close(fig)


def write_json(path: Path, obj: dict[str, Any]) -> None:
    """Write a JSON file (:func:`workbench.jsonsafe.json_text`: NaN as null, NumPy as Python).

    Parameters
    ----------
    path : Path
        The file to write (its folder must exist).
    obj : dict
        The content; a trailing newline follows the text.
    """
    write_text(path, json_text(obj) + "\n")


def versions() -> dict[str, str]:
    """Versions of Python and of the packages the results depend on.

    Returns
    -------
    dict of str to str
        ``python`` and ``workbench``, ``casadi``, ``numpy``, ``scipy``, ``control``
        (``"not installed"`` for a missing one).
    """
    out = {"python": platform.python_version()}
    for pkg in ("workbench", "casadi", "numpy", "scipy", "control"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def install_text(path: Path, text: str, force: bool = False) -> Path:
    """Install a fit file where designs read it: never through a symbolic link, and
    replacing an installed fit that differs only with ``force``.

    Parameters
    ----------
    path : Path
        The file to write (e.g. ``data/actuators/<study>.json``).
    text : str
        Its new content (JSON).
    force : bool
        Replace an existing fit that differs.

    Raises
    ------
    InputError
        ``path`` is a symbolic link (its target is never written), or an installed fit
        that differs is there and ``force`` is not given (the message says what differs).
    """
    path = Path(path)
    if path.is_symlink():
        raise InputError(
            f"{path} is a symbolic link (to {os.readlink(path)}): --install never writes "
            "through one; remove the link first"
        )
    if path.exists():
        if not path.is_file():
            raise InputError(f"{path} is not a file: --install refused")
        old = path.read_text(encoding="utf-8", errors="replace")
        diff = _json_differences(old, text)
        if diff and not force:
            raise InputError(
                f"an installed fit {path.name} is there and differs ({'; '.join(diff)}); "
                "give --force to replace it"
            )
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, text)


def _json_differences(old: str, new: str, most: int = 6) -> list[str]:
    """What differs between two installed fits (top-level keys, and parameter values)."""
    try:
        a, b = json.loads(old), json.loads(new)
    except ValueError:
        return ["the installed file is not JSON"] if old != new else []
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return ["content"] if a != b else []
    out = []
    for key in sorted(set(a) | set(b)):
        if key == "date":  # the day of the fit is not a difference of the fit
            continue
        va, vb = a.get(key), b.get(key)
        if va == vb:
            continue
        if isinstance(va, dict) and isinstance(vb, dict) and key == "parameters":
            for name in sorted(set(va) | set(vb)):
                if va.get(name) != vb.get(name):
                    out.append(f"parameter {name}: {va.get(name)!r} -> {vb.get(name)!r}")
        else:
            out.append(f"{key}: {str(va)[:40]} -> {str(vb)[:40]}")
    return out[:most] + ([f"... {len(out) - most} more"] if len(out) > most else [])


def check_writable(out: Path) -> Path:
    """Create ``out`` (and parents) and check that a file can be written there, before work.

    Parameters
    ----------
    out : Path
        The output folder.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    InputError
        The folder cannot be created or written (naming it and why).
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".write_check.", dir=out)
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        raise InputError(
            f"output folder {out} cannot be written: {err.strerror or err}; give --out a "
            "folder you can write"
        ) from None
    return out


class OutputLock:
    """An exclusive lock on an output folder for one run (see the module docstring).

    Parameters
    ----------
    out : Path
        The output folder (created, and checked writable, before the lock is taken).
    command : str
        What holds it, for the message a second run gets (e.g. ``"workbench run"``).

    Raises
    ------
    InputError
        On entering, when another live run holds the folder: naming it.
    """

    def __init__(self, out: Path, command: str = "") -> None:
        self.out = Path(out)
        self.command = command or " ".join(["workbench", *sys.argv[1:]])
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        self._new_dir = not self.out.exists()
        check_writable(self.out)
        path = self.out / LOCK_NAME
        self._new_lock = not path.exists()
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = json.loads(os.read(fd, 4096).decode() or "{}")
            except (ValueError, OSError):
                holder = {}
            os.close(fd)
            self._tidy(failed=True)
            who = (
                f"{holder.get('command', 'another run')} (pid {holder.get('pid', '?')} on "
                f"{holder.get('host', '?')}, since {holder.get('since', '?')})"
            )
            raise InputError(
                f"output folder {self.out} is in use by {who}; wait for it, or give another --out"
            ) from None
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": self.command,
            "since": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        self._fd = fd
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
            self._tidy(failed=exc_type is not None)

    def _tidy(self, failed: bool) -> None:
        """After a refused or failed run that wrote nothing: no folder or lock file of ours
        is left behind (a refusal writes nothing)."""
        if not failed:
            return
        path = self.out / LOCK_NAME
        try:
            left = [p.name for p in self.out.iterdir()]
            if self._new_lock and left == [LOCK_NAME]:
                path.unlink()
                if self._new_dir:
                    self.out.rmdir()
        except OSError:
            pass
