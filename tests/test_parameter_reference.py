"""docs/parameters.md lists every parameter of every identifiable model, as the code has it.

The tables are generated here from the element classes (name, unit, bounds, nominal,
description, and which model option adds the parameter); the test asserts that each
table appears verbatim in the document, so the reference cannot drift from the code.
Regenerate with ``python tests/test_parameter_reference.py`` and paste the output.
"""

from __future__ import annotations

import inspect
from pathlib import Path

from workbench.identify.records import MODELS

DOC = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"


def _options(cls: type) -> list[str]:
    """The element's switch options (keyword-only booleans of its constructor)."""
    sig = inspect.signature(cls.__init__)
    return [
        n
        for n, p in sig.parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY and isinstance(p.default, bool)
    ]


def _number(v: float) -> str:
    return f"{v:.6g}"


def parameter_table(model: str) -> str:
    """The Markdown table of a model's parameters over its switch options."""
    cls = MODELS[model]
    rows: dict[str, tuple] = {}
    for p in cls().parameters:
        rows[p.name] = (p, "always")
    for option in _options(cls):
        for p in cls(**{option: True}).parameters:
            rows.setdefault(p.name, (p, f"with `{option} = true`"))
    lines = [
        f"| `{model}` parameter | unit | lower | upper | nominal | what it is | present |",
        "|---|---|---|---|---|---|---|",
    ]
    for p, when in rows.values():
        lines.append(
            f"| `{p.name}` | {p.unit} | {_number(p.lower)} | {_number(p.upper)} | "
            f"{_number(p.nominal)} | {p.description} | {when} |"
        )
    return "\n".join(lines)


def test_every_model_has_its_table_in_the_parameter_reference():
    text = DOC.read_text()
    for model in MODELS:
        assert parameter_table(model) in text, f"{model}: regenerate its table in {DOC.name}"


if __name__ == "__main__":
    for name in MODELS:
        print(parameter_table(name), end="\n\n")
