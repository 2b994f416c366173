"""The figure of a limit front: TFE against travel."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["limit_front_figure"]


def limit_front_figure(doc: dict[str, Any]) -> Figure:
    """TFE (–) against travel (mm) of the optimal points of a front.

    Parameters
    ----------
    doc
        :meth:`workbench.limit.LimitFront.to_json` (ε and travel in m).

    Returns
    -------
    matplotlib.figure.Figure
    """
    ok = [p for p in doc["points"] if p["status"] == "optimal"]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    kind = ok[0]["kind"] if ok else "bound"
    ax.plot(
        [p["travel"] * 1e3 for p in ok],
        [p["tfe"] for p in ok],
        "o-",
        label=f"{doc['system']} {kind}",
    )
    ax.set_xlabel("travel max |q1 − qs|, mm")
    ax.set_ylabel("TFE")
    ax.set_title(f"Limit of performance, first {doc['window_s']:g} s of the record")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig
