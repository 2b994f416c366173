"""Design studies: reading and validating a design file, and running it.

A design study is a TOML file (``designs/*.toml``) with the sections ``[body]``,
``[suspension]`` and ``[excitation]`` (reference in the README). Every key is
checked on load: an unknown key, a missing key, a wrong type or an impossible value
is reported with the file, the key and what was expected (:class:`InputError`,
exit code 2). Relative paths resolve against the design file's folder.

The package's modules:

- :mod:`workbench.studies.specs` — the frozen specs each section resolves to;
- :mod:`workbench.studies.schema` — reading and validating the TOML into them (every
  default from :mod:`workbench.defaults`);
- :mod:`workbench.studies.build` — :class:`Design`, the validated study, and the
  builders of its loops, evaluators and problems.
"""

from __future__ import annotations

from pathlib import Path

from workbench.studies.build import Design
from workbench.studies.schema import read_design
from workbench.studies.specs import (
    CONTROLLED,
    SYSTEMS,
    TRAVEL_KINDS,
    BodySpec,
    ExcitationSpec,
    LoopSpec,
    SuspensionSpec,
    SystemSpec,
)

__all__ = [
    "Design",
    "BodySpec",
    "SuspensionSpec",
    "ExcitationSpec",
    "SystemSpec",
    "LoopSpec",
    "load_design",
    "SYSTEMS",
    "CONTROLLED",
    "TRAVEL_KINDS",
]


def load_design(path: str | Path, element_dir: str | Path | None = None) -> Design:
    """Read and validate a design study.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    element_dir : str or pathlib.Path or None
        A folder of fitted-element files (``<study>.json``, as ``workbench identify
        --install`` writes them) read instead of the design's own ``element`` and
        ``nlp_element`` files of the same name, where it has them: ``workbench run
        --refit`` uses it for a fresh identification. Every JSON file of the folder
        enters the study's digest.

    Returns
    -------
    Design
        The validated study, every loop of it built once (:meth:`Design.check_limits`).

    Raises
    ------
    InputError
        Naming the file, the key and what was expected, for anything wrong.
    """
    design = Design(**read_design(path, element_dir))
    design.check_limits()
    return design
