"""CasADi's C just-in-time compilation: the options every compiled function of the
workbench uses, and whether a compiler is there to use them.

Generated sources and objects go to the system's temporary folder, never to the working
directory (a killed process must not leave files in a user's checkout).
"""

from __future__ import annotations

import os
import shutil
import tempfile

__all__ = ["JIT_OPTIONS", "have_compiler"]

_JIT_DIR = os.path.join(tempfile.gettempdir(), "workbench_jit")
os.makedirs(_JIT_DIR, exist_ok=True)

#: Options of a CasADi Function compiled by the system's C compiler (``-O2``).
JIT_OPTIONS = {
    "jit": True,
    "compiler": "shell",
    "jit_name": "workbench_jit",
    "jit_temp_suffix": True,
    "jit_options": {"flags": ["-O2"], "directory": _JIT_DIR + os.sep},
}


def have_compiler() -> bool:
    """Whether a C compiler for CasADi's JIT (``cc`` or ``gcc``) is on the PATH."""
    return shutil.which("cc") is not None or shutil.which("gcc") is not None
