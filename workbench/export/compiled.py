"""Compiling an export with the machine's C compiler (tests, benchmarks, hardware-in-the-loop)."""

from __future__ import annotations

import ctypes
import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from workbench.errors import InputError, SolverError


def find_compiler() -> str | None:
    """Path of the machine's C compiler (``cc``, else ``gcc``), or ``None``."""
    return shutil.which("cc") or shutil.which("gcc")


class CompiledController:
    """An export compiled with the machine's C compiler and loaded through ctypes.

    Parameters
    ----------
    directory
        The export folder (with ``design_point.json``).
    flags
        Compiler flags (default ``-O2 -std=c99``).

    Raises
    ------
    InputError
        Not an export folder.
    SolverError
        No C compiler, or the compiler failed (its message included).
    """

    def __init__(self, directory: str | Path, flags: tuple[str, ...] = ("-O2", "-std=c99")):
        directory = Path(directory)
        meta_path = directory / "design_point.json"
        if not meta_path.is_file():
            raise InputError(f"{directory} is not an export folder (no design_point.json)")
        self.meta = json.loads(meta_path.read_text())
        self.prefix = self.meta["prefix"]
        self.n_meas = len(self.meta["controller"]["measurements"])
        self.n_cmd = len(self.meta["controller"]["commands"])
        cc = find_compiler()
        if cc is None:
            raise SolverError("no C compiler (cc or gcc) on the PATH")
        self._tmp = tempfile.TemporaryDirectory(prefix="wb_export_")
        lib = Path(self._tmp.name) / f"lib{self.prefix}.so"
        sources = [str(directory / f"{self.prefix}{s}.c") for s in ("", "_core")]
        cmd = [cc, *flags, "-fPIC", "-shared", *sources, "-o"]
        proc = subprocess.run([*cmd, str(lib), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise SolverError(f"compiling {directory / self.prefix}.c failed:\n{proc.stderr}")
        #: The compiler's warnings (empty when clean).
        self.warnings = proc.stderr
        self._lib = ctypes.CDLL(str(lib))
        sizeof = getattr(self._lib, f"{self.prefix}_sizeof")
        sizeof.restype = ctypes.c_size_t
        size = sizeof()
        self._struct = ctypes.create_string_buffer(int(size))
        run = getattr(self._lib, f"{self.prefix}_run")
        dbl = ctypes.POINTER(ctypes.c_double)
        run.argtypes = [ctypes.c_void_p, ctypes.c_long, dbl, dbl, dbl]
        run.restype = ctypes.c_int
        self._run = run
        self._init = getattr(self._lib, f"{self.prefix}_init")
        self._init.argtypes = [ctypes.c_void_p]

    def reset(self) -> None:
        """Put the controller at rest (``<prefix>_init``)."""
        self._init(self._struct)

    def run(self, measurements: np.ndarray, reset: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Step the compiled controller over a record (``<prefix>_run``).

        Parameters
        ----------
        measurements
            One row per sample, the export's measurement columns (SI).
        reset
            Start from rest (else continue from the current memory).

        Returns
        -------
        commands, force_desired
            One row per sample (the commands' units); the desired force on mass 1, N.
        """
        meas = np.ascontiguousarray(np.atleast_2d(measurements), dtype=float)
        if meas.shape[1] != self.n_meas:
            raise InputError(f"measurements need {self.n_meas} columns, got {meas.shape[1]}")
        n = meas.shape[0]
        cmd = np.zeros((n, self.n_cmd))
        fa = np.zeros(n)
        if reset:
            self.reset()
        dbl = ctypes.POINTER(ctypes.c_double)
        flag = self._run(
            self._struct,
            n,
            meas.ctypes.data_as(dbl),
            cmd.ctypes.data_as(dbl),
            fa.ctypes.data_as(dbl),
        )
        if flag != 0:
            raise SolverError(f"{self.prefix}_run returned {flag}")
        return cmd, fa
