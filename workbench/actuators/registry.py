"""Control elements from their fitted-parameter files in ``data/actuators/``.

A fit lands in ``data/actuators/<study>.json`` only when the user installs it
(``workbench identify STUDY --install``); designs name that file. The file's ``model``
says which element it is:

- ``bouc_wen_modified`` → :class:`~workbench.actuators.mr_damper.BoucWenDamper`
- ``mr_tanh`` → :class:`~workbench.actuators.mr_damper.AlgebraicDamper`
- ``tondu_lopez`` or ``polynomial`` (a muscle force law) →
  :class:`~workbench.actuators.muscle.MusclePair` around that law
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from workbench.actuators.base import ControlElement
from workbench.actuators.mr_damper import AlgebraicDamper, BoucWenDamper
from workbench.actuators.muscle import MuscleForceLaw, MusclePair
from workbench.errors import InputError

__all__ = ["load_element", "MR_MODELS", "MUSCLE_MODELS"]

MR_MODELS = ("bouc_wen_modified", "mr_tanh")
MUSCLE_MODELS = ("tondu_lopez", "polynomial")


def _read(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise InputError(
            f"fitted actuator file {path} does not exist (fit one with `workbench identify "
            "STUDY --install`)"
        )
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise InputError(f"not valid JSON: {err}", str(path)) from None
    if not isinstance(data, dict) or "model" not in data:
        raise InputError("a fitted actuator file needs a 'model' key", str(path))
    return data


def load_element(path: str | Path, options: dict[str, Any] | None = None) -> ControlElement:
    """The control element of a fitted-parameter file.

    Parameters
    ----------
    path
        ``data/actuators/<study>.json``.
    options
        Design-side options: for an MR damper ``current_max`` (A) and ``force_scale``
        (-, a damper of the same family sized for another load: every force-carrying
        parameter times the factor, so the force-velocity map scales exactly); for the
        muscle pair
        ``tau`` (s), ``bias_pressure`` (Pa), ``max_pressure`` (Pa), ``stroke`` (m),
        ``eps_mount`` (-).

    Raises
    ------
    InputError
        For a missing or unreadable file, an unknown model or option.
    """
    path = Path(path)
    data = _read(path)
    model = data["model"]
    opts = dict(options or {})
    if model in MR_MODELS:
        cls = BoucWenDamper if model == "bouc_wen_modified" else AlgebraicDamper
        kwargs = dict(data.get("model_options") or {})
        if "current_max" in opts:
            kwargs["current_max"] = float(opts.pop("current_max"))
        scale = float(opts.pop("force_scale", 1.0))
        if not (math.isfinite(scale) and scale > 0):
            raise InputError(f"force_scale {scale} must be positive", str(path))
        _no_more(opts, path, ("current_max", "force_scale"))
        values = dict(data.get("parameters") or {})
        if scale != 1.0:
            forms = {**getattr(cls, "DEFAULT_FORMS", {}), **(kwargs.get("forms") or {})}
            for k, v in values.items():
                if _scales_force(model, k, forms):
                    if isinstance(v, bool) or not isinstance(v, int | float):
                        raise InputError(f"parameters.{k}: {v!r} is not a number", str(path))
                    values[k] = float(v) * scale
        try:
            return cls(values=values, **kwargs)
        except TypeError as err:
            raise InputError(f"model options do not fit {model!r}: {err}", str(path)) from None
    if model in MUSCLE_MODELS:
        law = MuscleForceLaw.from_json(path)
        values: dict[str, float] = {}
        if "tau" in opts:
            values["tau"] = float(opts.pop("tau"))
        if "bias_pressure" in opts:
            values["p0"] = float(opts.pop("bias_pressure"))
        if "eps_mount" in opts:
            values["eps_mount"] = float(opts.pop("eps_mount"))
        kwargs = {}
        for key in ("max_pressure", "stroke"):
            if key in opts:
                kwargs[key] = float(opts.pop(key))
        _no_more(opts, path, ("tau", "bias_pressure", "eps_mount", "max_pressure", "stroke"))
        return MusclePair(law, values=values, **kwargs)
    raise InputError(
        f"unknown model {model!r}; expected one of {list(MR_MODELS + MUSCLE_MODELS)}", str(path)
    )


def _scales_force(model: str, name: str, forms: dict[str, str]) -> bool:
    """Whether parameter ``name`` carries force, so that scaling it scales the force.

    Modified Bouc–Wen: α, c0, c1, k0, k1 and f_offset (ẏ is invariant when all of α, k0,
    c0, c1 scale together; F = c1 ẏ + k1 (x − x0) + f_offset then scales); β, γ, A, n, x0
    do not. Of a current law q0 exp(q1 i) (``forms``) only q0 scales: q1 is a rate in 1/A.
    Algebraic tanh law: every coefficient but β and δ, which shape the tanh. The coil
    lag ``tau_coil`` (s) never scales.
    """
    if name == "tau_coil":
        return False
    if model == "bouc_wen_modified":
        if name == "f_offset":  # the force offset (N) is a force
            return True
        law, _, k = name.partition("_")
        if law not in ("alpha", "c0", "c1", "k0", "k1"):
            return False
        return not (forms.get(law) == "exponential" and k == "1")
    return name not in ("beta", "delta")


def _no_more(opts: dict[str, Any], path: Path, known: tuple[str, ...]) -> None:
    if opts:
        raise InputError(
            f"unknown option(s) {sorted(opts)} for the element of {path.name}; "
            f"expected some of {list(known)}"
        )
