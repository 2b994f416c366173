"""Model choice: several candidate models fitted to the same records (issue 7, part 3).

A model-choice study is a record-based study (:mod:`workbench.identify.records`) that
names several candidates instead of one ``model``, either by model name::

    models = ["bouc_wen_modified", "mr_tanh"]    # each with its default options

or as a list of tables, each with its own options and parameter keys::

    [[candidates]]
    name = "bouc_wen_separate_gamma"              # letters, digits, _ . -
    model = "bouc_wen_modified"
    model_options = { separate_gamma = true }
    # optional: free, fixed, bounds, start (the keys of a single study)

with ``choose = "bic"`` (default), ``"aic"`` or a candidate's name, and ``install_as``
(the name ``--install`` gives the chosen fit in ``data/actuators/``, default the study's
stem). Every other key (``data_root``, ``columns``, ``units``, ``velocity``, ``signals``,
``records``, ``starts``, ``warmup``, ...) is shared by all candidates and means what it
means in a single study: each candidate's study is the shared keys with its own, and is
validated by :func:`~workbench.identify.records.study_from_table` (what
:func:`~workbench.identify.records.load_study` uses), so a model-choice
study accepts exactly what a single study accepts.

Every candidate is fitted by :func:`~workbench.identify.records.fit_records` to the same
fit records, and evaluated on the same validation records.

Information criteria
--------------------
The fit minimises ``RSS = Σ_j NRMSE_j²`` over the fit records, the sum of squares of the
residuals ``r = (F_model − F_meas)/‖F_meas − mean(F_meas)‖₂`` of record j over its
evaluated samples (docs/science.md §5). That is the maximum-likelihood estimate under
independent Gaussian residuals ``r ~ N(0, σ²)`` (each record's force noise in proportion
to its force range); with σ² at its estimate ``RSS/N`` the log-likelihood is
``ln L = −N/2 (ln(2π RSS/N) + 1)``, and without the terms all candidates share on the
same records

    ``AIC = N ln(RSS/N) + 2 k``      (Akaike 1974, IEEE Trans. Autom. Control 19(6))
    ``BIC = N ln(RSS/N) + k ln N``   (Schwarz 1978, Ann. Statist. 6(2))

with N the evaluated fit samples (all fit records, warm-up left out) and k the free
parameters of the candidate. Lower is better; the table also gives the differences to
the best candidate. Caveat: the residuals of smoothed or finely sampled records are
correlated, so N overstates the independent samples and both penalties are too weak
there; the validation NRMSE, on records not fitted, is the check beside them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.errors import InputError, SolverError
from workbench.identify.records import (
    IdentificationResult,
    RecordStudy,
    fit_records,
    install_fit,
    load_records,
    study_from_table,
)
from workbench.jsonsafe import json_safe
from workbench.outputs import write_csv, write_text
from workbench.tomlfile import read_toml

__all__ = [
    "Candidate",
    "CandidateScore",
    "ModelChoiceResult",
    "ModelChoiceStudy",
    "information_criteria",
    "install_choice",
    "is_model_choice",
    "load_choice_study",
    "run_choice_study",
    "score_result",
]

#: Keys of a model-choice study besides the shared keys of a single study.
_CHOICE_KEYS = {"models", "candidates", "choose", "install_as"}
#: Keys of one ``[[candidates]]`` table.
_CANDIDATE_KEYS = {"name", "model", "model_options", "free", "fixed", "bounds", "start"}
#: Per-model keys of a single study: only inside ``[[candidates]]`` here.
_MODEL_KEYS = {"model_options", "free", "fixed", "bounds", "start"}
_CRITERIA = ("bic", "aic")
_NAME = re.compile(r"[A-Za-z0-9_.\-]+")


def is_model_choice(spec: dict[str, Any]) -> bool:
    """Whether a parsed study file is a model-choice study (has ``models`` or
    ``candidates``).

    Parameters
    ----------
    spec
        The study file's TOML table.
    """
    return "models" in spec or "candidates" in spec


# -- the study -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Candidate:
    """One candidate model of a model-choice study.

    Parameters
    ----------
    name
        Its name in tables and output folders.
    model
        Model name (a key of :data:`workbench.identify.records.MODELS`).
    keys
        Its own study keys (``model_options``, ``free``, ``fixed``, ``bounds``,
        ``start``) as given.
    """

    name: str
    model: str
    keys: dict[str, Any]


@dataclass(frozen=True)
class ModelChoiceStudy:
    """A validated model-choice study.

    Attributes
    ----------
    path
        The study file.
    name
        Its stem.
    candidates
        The candidates, in the file's order.
    studies
        One record study per candidate (shared keys plus its own), same order.
    choose
        ``"bic"``, ``"aic"`` or a candidate's name.
    install_as
        Name of the installed fit (``data/actuators/<install_as>.json``).
    """

    path: Path
    name: str
    candidates: tuple[Candidate, ...]
    studies: tuple[RecordStudy, ...]
    choose: str
    install_as: str

    def to_json(self) -> dict[str, Any]:
        """The resolved specification as plain data."""
        return {
            "path": str(self.path),
            "choose": self.choose,
            "install_as": self.install_as,
            "candidates": [
                {"name": c.name, "model": c.model, "study": s.to_json()}
                for c, s in zip(self.candidates, self.studies, strict=True)
            ],
        }


def _candidates(raw: dict[str, Any], src: str) -> list[Candidate]:
    if "models" in raw and "candidates" in raw:
        raise InputError("keys 'models' and 'candidates' are both given; expected one of them", src)
    if "models" in raw:
        models = raw["models"]
        if not isinstance(models, list) or not all(isinstance(m, str) for m in models):
            raise InputError(f"key 'models' must be a list of model names, got {models!r}", src)
        out = [Candidate(m, m, {}) for m in models]
    else:
        tables = raw["candidates"]
        if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
            raise InputError("key 'candidates' must be an array of tables ([[candidates]])", src)
        out = []
        for k, table in enumerate(tables):
            where = f"candidates[{k}]"
            extra = set(table) - _CANDIDATE_KEYS
            if extra:
                raise InputError(
                    f"key '{where}': unknown key(s) {sorted(extra)}; expected some of "
                    f"{sorted(_CANDIDATE_KEYS)}",
                    src,
                )
            for key in ("name", "model"):
                if not isinstance(table.get(key), str):
                    raise InputError(f"key '{where}.{key}' missing or not a string", src)
            keys = {n: v for n, v in table.items() if n not in ("name", "model")}
            out.append(Candidate(table["name"], table["model"], keys))
    if len(out) < 2:
        raise InputError(
            f"a model-choice study needs at least 2 candidates, got {len(out)} "
            "(key 'models' or 'candidates')",
            src,
        )
    seen: set[str] = set()
    for c in out:
        if not _NAME.fullmatch(c.name):
            raise InputError(
                f"candidate name {c.name!r}: expected letters, digits, '_', '.' or '-' "
                "(it names an output folder)",
                src,
            )
        if c.name in seen:
            raise InputError(f"candidate name {c.name!r} is given twice", src)
        seen.add(c.name)
    return out


def load_choice_study(
    path: str | os.PathLike[str], data_root: str | os.PathLike[str] | None = None
) -> ModelChoiceStudy:
    """Read and validate a model-choice study file (TOML).

    Parameters
    ----------
    path
        The study file.
    data_root
        Folder of the records, overriding the study's ``data_root`` (relative to the
        study file's folder).

    Returns
    -------
    ModelChoiceStudy

    Raises
    ------
    InputError
        For a missing or malformed file, a ``model`` key (candidates name their
        models), both or neither of ``models`` and ``candidates``, fewer than two
        candidates, a repeated or unsafe name, per-model keys at the top level, an
        unknown ``choose``, or anything :func:`~workbench.identify.records.load_study`
        refuses in a candidate's study (the message names the candidate).
    """
    path = Path(path)
    src = str(path)
    raw = read_toml(path, "study")
    if not is_model_choice(raw):
        raise InputError("not a model-choice study: expected key 'models' or 'candidates'", src)
    if "model" in raw:
        raise InputError(
            "key 'model': a model-choice study names its models in 'models' or "
            "[[candidates]], not in 'model'",
            src,
        )
    top_model_keys = sorted(_MODEL_KEYS & set(raw))
    if top_model_keys:
        raise InputError(
            f"key(s) {top_model_keys} at the top level: parameter names differ between "
            "models; give them per candidate in [[candidates]]",
            src,
        )
    candidates = _candidates(raw, src)
    names = [c.name for c in candidates]
    choose = raw.get("choose", "bic")
    if not isinstance(choose, str) or (choose not in _CRITERIA and choose not in names):
        raise InputError(
            f"key 'choose': {choose!r}; expected 'bic', 'aic' or a candidate name {names}", src
        )
    install_as = raw.get("install_as", path.stem)
    if not isinstance(install_as, str) or not _NAME.fullmatch(install_as):
        raise InputError(
            f"key 'install_as': {install_as!r}; expected a file stem (letters, digits, "
            "'_', '.', '-')",
            src,
        )
    shared = {k: v for k, v in raw.items() if k not in _CHOICE_KEYS}
    studies = []
    for k, cand in enumerate(candidates):
        # the candidate's study, validated by the single-study parser itself
        where = f"candidates[{k}]" if "candidates" in raw else f"models[{k}]"
        table = {**shared, "model": cand.model, **cand.keys}
        study = study_from_table(
            table, path, data_root, source=f"{src} (candidate {cand.name!r}, {where})"
        )
        studies.append(dataclasses.replace(study, name=f"{path.stem}-{cand.name}"))
    return ModelChoiceStudy(
        path=path,
        name=path.stem,
        candidates=tuple(candidates),
        studies=tuple(studies),
        choose=choose,
        install_as=install_as,
    )


# -- scores ------------------------------------------------------------------------------
def information_criteria(rss: float, n: int, k: int) -> tuple[float, float]:
    """AIC and BIC of a least-squares fit with Gaussian residuals (module docstring).

    Parameters
    ----------
    rss
        Residual sum of squares (here Σ NRMSE² over the fit records, dimensionless).
    n
        Number of residual samples N.
    k
        Number of free parameters.

    Returns
    -------
    (AIC, BIC)
        ``N ln(RSS/N) + 2k`` and ``N ln(RSS/N) + k ln N``.
    """
    if n < 1 or rss <= 0 or not math.isfinite(rss):
        return math.nan, math.nan
    base = n * math.log(rss / n)
    return base + 2 * k, base + k * math.log(n)


@dataclass(frozen=True)
class CandidateScore:
    """One row of the model-choice table.

    Attributes
    ----------
    name, model
        Candidate name and model.
    status, converged
        Ipopt's final status and whether it is a success.
    k
        Free parameters.
    n
        Residual samples N (evaluated samples of the fit records).
    rss
        Σ NRMSE² over the fit records (dimensionless).
    aic, bic
        Information criteria (module docstring); ``delta_aic``, ``delta_bic`` above the
        least among the candidates.
    fit_nrmse, validate_nrmse
        Mean NRMSE over the fit and the validation records (None without validation
        records).
    elapsed_s
        Wall time of the candidate's fit (s).
    """

    name: str
    model: str
    status: str
    converged: bool
    k: int
    n: int
    rss: float
    aic: float
    bic: float
    delta_aic: float
    delta_bic: float
    fit_nrmse: float | None
    validate_nrmse: float | None
    elapsed_s: float

    def to_json(self) -> dict[str, Any]:
        """Plain data (NaN as None)."""
        out = dataclasses.asdict(self)
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in out.items()
        }


def score_result(result: IdentificationResult) -> tuple[int, int, float]:
    """k, N and RSS of a fitted candidate.

    Parameters
    ----------
    result
        A record-based identification result.

    Returns
    -------
    (k, N, RSS)
        Free parameters, evaluated fit samples, Σ NRMSE² over the fit records.
    """
    k = len(result.parameters) - len(result.fixed)
    fits = [r for r in result.records if r.role == "fit"]
    n = int(sum(r.samples for r in fits))
    rss = float(sum(r.nrmse**2 for r in fits))
    return k, n, rss


def _scores(names: Sequence[str], results: Sequence[IdentificationResult]) -> list[CandidateScore]:
    rows = []
    for name, res in zip(names, results, strict=True):
        k, n, rss = score_result(res)
        aic, bic = information_criteria(rss, n, k)
        rows.append((name, res, k, n, rss, aic, bic))
    finite_aic = [r[5] for r in rows if math.isfinite(r[5])]
    finite_bic = [r[6] for r in rows if math.isfinite(r[6])]
    best_aic = min(finite_aic) if finite_aic else math.nan
    best_bic = min(finite_bic) if finite_bic else math.nan
    return [
        CandidateScore(
            name=name,
            model=res.model,
            status=res.status,
            converged=res.converged,
            k=k,
            n=n,
            rss=rss,
            aic=aic,
            bic=bic,
            delta_aic=aic - best_aic,
            delta_bic=bic - best_bic,
            fit_nrmse=res.mean_nrmse("fit"),
            validate_nrmse=res.mean_nrmse("validate"),
            elapsed_s=res.elapsed_s,
        )
        for name, res, k, n, rss, aic, bic in rows
    ]


def _choose(choose: str, scores: Sequence[CandidateScore]) -> str | None:
    """The chosen candidate: the named one, or the least criterion among the converged
    candidates (None when none converged)."""
    if choose not in _CRITERIA:
        return choose
    pool = [s for s in scores if s.converged and math.isfinite(getattr(s, choose))]
    if not pool:
        return None
    return min(pool, key=lambda s: getattr(s, choose)).name


# -- the result ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ModelChoiceResult:
    """Outcome of a model-choice study.

    Attributes
    ----------
    study, study_path
        Study name (stem) and file.
    criterion
        The study's ``choose``.
    chosen
        Name of the chosen candidate, or None when no candidate converged.
    install_as
        Name of the installed fit.
    scores
        The table, one :class:`CandidateScore` per candidate in the study's order.
    results
        Each candidate's :class:`~workbench.identify.records.IdentificationResult`.
    elapsed_s
        Wall time of all fits (s).
    spec
        The resolved specification.
    """

    study: str
    study_path: str
    criterion: str
    chosen: str | None
    install_as: str
    scores: tuple[CandidateScore, ...]
    results: tuple[IdentificationResult, ...]
    elapsed_s: float
    spec: dict[str, Any]

    def chosen_result(self) -> IdentificationResult | None:
        """The chosen candidate's fit, or None."""
        for s, r in zip(self.scores, self.results, strict=True):
            if s.name == self.chosen:
                return r
        return None

    @property
    def converged(self) -> bool:
        """Whether the chosen candidate's fit converged (False when none is chosen)."""
        res = self.chosen_result()
        return bool(res is not None and res.converged)

    @property
    def status(self) -> str:
        """Ipopt's status of the chosen fit (or a note that none was chosen)."""
        res = self.chosen_result()
        return res.status if res is not None else "no candidate converged"

    def to_frame(self) -> pd.DataFrame:
        """The model-choice table, one row per candidate, with a ``chosen`` column."""
        frame = pd.DataFrame([s.to_json() for s in self.scores])
        frame["chosen"] = frame["name"] == self.chosen
        return frame

    def to_json(self) -> dict[str, Any]:
        """Plain data: the table, the chosen candidate, each candidate's parameters."""
        chosen = self.chosen_result()
        return {
            "kind": "model_choice",
            "study": self.study,
            "study_path": self.study_path,
            "criterion": self.criterion,
            "chosen": self.chosen,
            "model": chosen.model if chosen is not None else None,
            "status": self.status,
            "converged": self.converged,
            "install_as": self.install_as,
            "definitions": {
                "rss": "sum over the fit records of NRMSE^2 (docs/science.md §5)",
                "n": "evaluated samples of the fit records (warm-up left out)",
                "k": "free parameters",
                "aic": "N ln(RSS/N) + 2k",
                "bic": "N ln(RSS/N) + k ln N",
                "chosen": "the named candidate, or the least criterion among the "
                "converged candidates",
            },
            "table": [s.to_json() for s in self.scores],
            "candidates": {
                s.name: {
                    "model": r.model,
                    "model_options": r.model_options,
                    "parameters": r.parameters,
                    "standard_errors": r.standard_errors,
                    "fixed": list(r.fixed),
                    "records": [rec.to_json() for rec in r.records],
                    "reference_mean_nrmse_by_role": {
                        role: r.reference_mean_nrmse(role) for role in ("fit", "validate")
                    },
                }
                for s, r in zip(self.scores, self.results, strict=True)
            },
            "elapsed_s": self.elapsed_s,
            "spec": self.spec,
        }

    def table_markdown(self) -> str:
        """The table as Markdown."""

        def fmt(v: float | None, spec: str = ".4f") -> str:
            return "–" if v is None or not math.isfinite(v) else format(v, spec)

        lines = [
            "| candidate | model | fit NRMSE | validation NRMSE | k | N | RSS | AIC | ΔAIC "
            "| BIC | ΔBIC | status | time [s] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for s in self.scores:
            mark = " (chosen)" if s.name == self.chosen else ""
            lines.append(
                f"| {s.name}{mark} | {s.model} | {fmt(s.fit_nrmse)} | "
                f"{fmt(s.validate_nrmse)} | {s.k} | {s.n} | {fmt(s.rss, '.5g')} | "
                f"{fmt(s.aic, '.1f')} | {fmt(s.delta_aic, '.1f')} | {fmt(s.bic, '.1f')} | "
                f"{fmt(s.delta_bic, '.1f')} | {s.status} | {s.elapsed_s:.1f} |"
            )
        return "\n".join(lines)

    def report(self) -> str:
        """A short Markdown report: the table, the choice and how it is made."""
        ref = self.results[0].reference_mean_nrmse("fit") if self.results else None
        ref_val = self.results[0].reference_mean_nrmse("validate") if self.results else None
        crit = self.criterion
        how = (
            f"least {crit.upper()} among the converged candidates"
            if crit in _CRITERIA
            else f"named in the study (choose = {crit!r})"
        )
        lines = [
            f"# Model choice: {self.study}",
            "",
            f"- chosen: **{self.chosen or 'none (no candidate converged)'}** ({how}); "
            f"`--install` writes it as data/actuators/{self.install_as}.json",
            "- every candidate fitted to the same fit records and evaluated on the same "
            "validation records; NRMSE = ‖F_model − F_meas‖₂/‖F_meas − mean‖₂ per record "
            "(docs/science.md §5), means over records",
            "- RSS = Σ NRMSE² over the fit records (what the fit minimises), N = evaluated "
            "fit samples, k = free parameters; AIC = N ln(RSS/N) + 2k, BIC = N ln(RSS/N) "
            "+ k ln N (Gaussian residuals, σ² at its estimate; Akaike 1974, Schwarz 1978)",
            "- the residuals of smoothed or finely sampled records are correlated: N "
            "overstates the independent samples and the penalties are then too weak; "
            "the validation NRMSE is the check beside them",
        ]
        if ref is not None:
            lines.append(
                f"- published UTFSM fit on the same records (reference, not refitted): "
                f"fit {ref:.4f}, validation {'–' if ref_val is None else f'{ref_val:.4f}'}"
            )
        lines += ["", self.table_markdown(), ""]
        lines.append("Each candidate's own results (report, figures, parameters): `<candidate>/`.")
        lines.append("")
        return "\n".join(lines)

    def summary_lines(self) -> list[str]:
        """One line per candidate for the terminal."""
        out = []
        for s in self.scores:
            val = "–" if s.validate_nrmse is None else f"{s.validate_nrmse:.4f}"
            fit = "–" if s.fit_nrmse is None else f"{s.fit_nrmse:.4f}"
            mark = "  <- chosen" if s.name == self.chosen else ""
            out.append(
                f"  {s.name:<28} k {s.k:>3}  NRMSE fit {fit} validate {val}  "
                f"BIC {s.bic:.1f}  AIC {s.aic:.1f}  {s.status}{mark}"
            )
        return out

    def write(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write model_choice.csv, summary.json, report.md and each candidate's results
        in ``<out_dir>/<candidate>/``.

        Parameters
        ----------
        out_dir
            Folder (created if missing).

        Returns
        -------
        Path
            The folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_csv(self.to_frame(), out / "model_choice.csv")
        write_text(out / "summary.json", json.dumps(json_safe(self.to_json()), indent=2) + "\n")
        write_text(out / "report.md", self.report())
        for s, r in zip(self.scores, self.results, strict=True):
            r.write(out / s.name)
        return out


# -- running -------------------------------------------------------------------------------
def run_choice_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> ModelChoiceResult:
    """Fit every candidate of a model-choice study and choose (no files written).

    Parameters
    ----------
    path
        The study file (TOML).
    data_root
        Folder of the records, overriding the study's ``data_root``.
    progress
        Called with progress messages (default: none).

    Returns
    -------
    ModelChoiceResult
        Also when some or all candidates did not converge.
    """
    say = progress or (lambda message: None)
    t0 = time.perf_counter()
    study = load_choice_study(path, data_root)
    results = []
    for k, (cand, cstudy) in enumerate(zip(study.candidates, study.studies, strict=True)):
        say(f"candidate {k + 1}/{len(study.candidates)}: {cand.name} ({cand.model})")
        results.append(fit_records(cstudy, load_records(cstudy), say))
    names = [c.name for c in study.candidates]
    scores = _scores(names, results)
    chosen = _choose(study.choose, scores)
    result = ModelChoiceResult(
        study=study.name,
        study_path=str(study.path),
        criterion=study.choose,
        chosen=chosen,
        install_as=study.install_as,
        scores=tuple(scores),
        results=tuple(results),
        elapsed_s=time.perf_counter() - t0,
        spec=study.to_json(),
    )
    say(f"{study.name}: chosen {chosen or 'none'} ({study.choose})")
    return result


def install_choice(
    result: ModelChoiceResult, data_dir: str | os.PathLike[str], force: bool = False
) -> Path:
    """Install the chosen candidate's fit where designs read it.

    The file is the one :func:`workbench.identify.records.install_fit` writes, named
    ``<install_as>.json``, with a ``model_choice`` entry (criterion, chosen, table).

    Parameters
    ----------
    result
        A model-choice result.
    data_dir
        The ``data`` folder or its ``actuators`` folder.
    force
        Replace an installed fit that differs.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    SolverError
        When no candidate was chosen (none converged).
    """
    chosen = result.chosen_result()
    if chosen is None:
        raise SolverError(f"{result.study}: no candidate converged; nothing to install")
    choice = {
        "study": Path(result.study_path).name,
        "criterion": result.criterion,
        "chosen": result.chosen,
        "table": [s.to_json() for s in result.scores],
    }
    return install_fit(
        dataclasses.replace(chosen, study=result.install_as),
        data_dir,
        extra={"model_choice": choice},
        force=force,
    )
