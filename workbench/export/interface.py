"""The files around CasADi's generated step: the C interface and the target's README.

Their text is package data, ``workbench/export/templates/*.in``
(:class:`string.Template`, ``${name}`` fields); this module fills the fields.
"""

from __future__ import annotations

import math
from importlib import resources
from string import Template
from typing import Any

import casadi as ca

from workbench.export.controller import RK4_ACCURACY, DigitalController

__all__ = ["c_header", "c_source", "readme", "c_double"]


def _template(name: str) -> Template:
    """The template ``templates/<name>`` of this package."""
    text = resources.files("workbench.export").joinpath("templates", name).read_text("utf-8")
    return Template(text)


def c_double(value: float) -> str:
    """A float as a C literal (``repr``; ``NAN`` where not finite).

    Parameters
    ----------
    value
        The number.

    Returns
    -------
    str
        The C literal.
    """
    return repr(float(value)) if math.isfinite(value) else "NAN"


def c_header(ctrl: DigitalController, prefix: str, meta: dict[str, Any], sizes: dict) -> str:
    """Text of ``<prefix>.h``: rate, gains, signal indices and limits, struct, functions.

    Parameters
    ----------
    ctrl
        The exported controller.
    prefix
        Prefix of the C symbols and files.
    meta
        The export's metadata (``design_point.json``).
    sizes
        Work sizes of the generated step: ``arg``, ``res``, ``iw``, ``w``.

    Returns
    -------
    str
        The header.
    """
    P = prefix.upper()
    point = f"point {meta['point']} of the stored front" if meta["point"] else "gains given"
    meas = [
        f"#define {P}_MEAS_{s.name.upper()} {i} /* {s.description}, {s.unit} */"
        for i, s in enumerate(ctrl.measurements)
    ]
    cmds: list[str] = []
    for i, s in enumerate(ctrl.commands):
        n = s.name.upper()
        cmds += [
            f"#define {P}_CMD_{n} {i} /* {s.description}, {s.unit} */",
            f"#define {P}_CMD_{n}_MIN {c_double(s.lower)} /* {s.unit} */",
            f"#define {P}_CMD_{n}_MAX {c_double(s.upper)} /* {s.unit} */",
        ]
    return _template("interface.h.in").substitute(
        prefix=prefix,
        P=P,
        workbench_version=meta["versions"].get("workbench", "?"),
        casadi_version=ca.__version__,
        design=meta["design"],
        design_digest=meta["design_digest"],
        system=meta["system"],
        point=point,
        parameters_text=_parameters_text(ctrl),
        rate=f"{ctrl.rate_hz:g}",
        delay_ms=f"{ctrl.delay_s * 1e3:g}",
        rate_c=c_double(ctrl.rate_hz),
        period_c=c_double(ctrl.h),
        delay_c=c_double(ctrl.delay_s),
        parameter_defines=_parameter_defines(ctrl, P),
        n_meas=len(ctrl.measurements),
        n_cmd=len(ctrl.commands),
        n_state=max(1, ctrl.n_state),
        measurement_defines="\n".join(meas),
        command_defines="\n".join(cmds),
        sz_arg=sizes["arg"],
        sz_res=sizes["res"],
        sz_iw=sizes["iw"],
        sz_w=sizes["w"],
        state_names=", ".join(ctrl.state_names) or "nothing (a static policy)",
    )


def c_source(ctrl: DigitalController, prefix: str, core: str) -> str:
    """Text of ``<prefix>.c``: ``_init``, ``_step``, ``_run`` around the generated step.

    Parameters
    ----------
    ctrl
        The exported controller.
    prefix
        Prefix of the C symbols and files.
    core
        Name of CasADi's generated file and symbol prefix (``<prefix>_core``).

    Returns
    -------
    str
        The source.
    """
    return _template("interface.c.in").substitute(
        prefix=prefix,
        P=prefix.upper(),
        core=core,
        name=ctrl.name,
        state0=", ".join(c_double(v) for v in ctrl.initial_state()) or "0.0",
    )


def _parameters_text(ctrl: DigitalController) -> str:
    """The header's one-line statement of the controller's parameters."""
    if ctrl.structure.is_default:
        return f"k1 = {ctrl.gains[0]:.10g} N/m, k2 = {ctrl.gains[1]:.10g} N s/m"
    units = ctrl.structure.units()
    return ", ".join(
        f"{n} = {v:.10g} {units[n]}"
        for n, v in zip(ctrl.structure.parameter_names, ctrl.gains, strict=True)
    )


def _parameter_defines(ctrl: DigitalController, P: str) -> str:
    """``#define`` lines of the controller's parameters (``_K1``, ``_K2`` for eq. 4.14)."""
    if ctrl.structure.is_default:
        return (
            f"#define {P}_K1 {c_double(ctrl.gains[0])} /* N/m, eq. 4.14 */\n"
            f"#define {P}_K2 {c_double(ctrl.gains[1])} /* N s/m, eq. 4.14 */"
        )
    units = ctrl.structure.units()
    return "\n".join(
        f"#define {P}_{n.upper()} {c_double(v)} /* {units[n]} */"
        for n, v in zip(ctrl.structure.parameter_names, ctrl.gains, strict=True)
    )


def _gains_text(ctrl: DigitalController) -> str:
    """The README's line of the controller's parameters."""
    if ctrl.structure.is_default:
        return (
            f"- Gains (eq. 4.14, F_a = k1 (q1 − qs) + k2 q̇1): k1 = {ctrl.gains[0]:.10g} N/m,\n"
            f"  k2 = {ctrl.gains[1]:.10g} N s/m"
        )
    st = ctrl.structure
    filters = ", ".join(f"{s} (order {o})" for s, o in st.filters) or "none"
    return (
        f"- Controller: F_a = Σ k_s y_s over the signals {', '.join(st.signals)}; low-pass "
        f"filters (zero-order hold at the rate, their states in the struct): {filters}\n"
        f"- Parameters: {_parameters_text(ctrl)}"
    )


def _design_point(meta: dict[str, Any]) -> str:
    """Where the README says the gains came from."""
    if not meta["point"]:
        return "gains given on the command line (not from a front)"
    fr = meta["front"]
    tfe = "?" if fr.get("tfe") is None else f"{fr['tfe']:.4g}"
    travel = "?" if fr.get("travel") is None else f"{fr['travel'] * 1e3:.3g} mm"
    return (
        f"point {meta['point']} of the stored front `{fr['front_file']}` (TFE {tfe}, "
        f"travel {travel}, status {fr['status']}; file SHA-256 `{fr['front_sha256']}`)"
    )


def _sensor_text(ctrl: DigitalController) -> str:
    """The README's paragraph on the velocity measurement."""
    if ctrl.sensor_matrices is None:
        return "The seat velocity is taken as measured (ideal velocity sensor)."
    a, b, c, dd = ctrl.sensor_matrices
    return (
        "The seat acceleration is integrated by the sensor chain of the design, "
        f"v = 1/(s + ω_c) a with f_c = {ctrl.sensor.highpass_hz:g} Hz (an integrator with "
        "a high-pass), discretised exactly for an acceleration linear between samples "
        f"(first-order hold): w[k+1] = {a:.12g} w[k] + {b:.12g} a[k], "
        f"v[k] = {c:.12g} w[k] + {dd:.12g} a[k], w[0] = 0."
    )


def _observer_text(ctrl: DigitalController) -> str:
    """The README's paragraph on the element observer."""
    if not ctrl.has_observer:
        return "The command does not depend on the element's internal state: no observer."
    return (
        f"The inverse of `{ctrl.element.name}` needs its internal state "
        f"({', '.join(ctrl.element.states)}), which is not measurable: the step runs an "
        "observer, the element's own dynamics integrated from the previous sample to this "
        "one with the commands the element received held (each arriving "
        f"{ctrl.delay_s * 1e3:g} ms after it was sent) and the measured deflection and "
        f"relative velocity interpolated linearly (RK4, {ctrl.observer_substeps} sub-steps "
        "a sample, "
        f"h·|λ| ≤ {RK4_ACCURACY} for the element's fastest rate "
        f"{ctrl.observer_rate:.3g} 1/s up to {ctrl.velocity_max:g} m/s; RK4 stays stable to "
        f"about {2.78 / RK4_ACCURACY * ctrl.velocity_max:.2g} m/s). On the first step it "
        "starts from the element's initial state at the measured deflection."
    )


def readme(ctrl: DigitalController, prefix: str, meta: dict[str, Any]) -> str:
    """Text of the export's ``README.md``: provenance, build, call, signals, limits.

    Parameters
    ----------
    ctrl
        The exported controller.
    prefix
        Prefix of the C symbols and files.
    meta
        The export's metadata (``design_point.json``).

    Returns
    -------
    str
        The README.
    """
    P = prefix.upper()
    rule = {
        "damper": "the dissipativity rule of a damper (docs/science.md §4: the desired force only "
        "where it opposes the stroke velocity, else the minimum input)",
        "spring": "the dissipativity rule of a spring (docs/science.md §4: the desired force only "
        "where it opposes the stroke, else the minimum input)",
    }.get(ctrl.element.kind, "no dissipativity rule (a force actuator can push and pull)")
    return _template("README.md.in").substitute(
        prefix=prefix,
        P=P,
        casadi_version=ca.__version__,
        design=meta["design"],
        design_file=meta["design_file"],
        design_digest=meta["design_digest"],
        system=meta["system"],
        element=ctrl.element.name,
        kind=ctrl.element.kind,
        source=_design_point(meta),
        gains_text=_gains_text(ctrl),
        rate=f"{ctrl.rate_hz:g}",
        period=f"{ctrl.h:g}",
        minimum_rate=f"{ctrl.describe()['minimum_rate_hz']:g}",
        delay_ms=f"{ctrl.delay_s * 1e3:g}",
        set_meas="\n".join(
            f"  meas[{P}_MEAS_{s.name.upper()}] = ...;  /* {s.unit} */" for s in ctrl.measurements
        ),
        send_cmd="\n".join(
            f"    /* send cmd[{P}_CMD_{s.name.upper()}] ({s.unit}) */" for s in ctrl.commands
        ),
        meas_rows="\n".join(
            f"| {i} | `{P}_MEAS_{s.name.upper()}` | {s.description} | {s.unit} |"
            for i, s in enumerate(ctrl.measurements)
        ),
        cmd_rows="\n".join(
            f"| {i} | `{P}_CMD_{s.name.upper()}` | {s.description} | {s.unit} | "
            f"{s.lower:g} | {s.upper:g} |"
            for i, s in enumerate(ctrl.commands)
        ),
        travel_limit_mm=f"{meta['travel_limit_m'] * 1e3:g}",
        sensor=_sensor_text(ctrl),
        rule=rule,
        observer=_observer_text(ctrl),
    )
