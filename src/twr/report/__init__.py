"""The reproduction report: every experiment run (or reused from the cache), its figures,
the claims table derived from the metrics by :mod:`twr.analysis.claims`, the errata table of
docs/errata.md, written as ``report.html`` (self-contained: figures embedded as base64 PNG,
no network), ``report.md``, ``metrics.json`` and ``figures/*.png``."""

from __future__ import annotations

import base64
import datetime
import math
import os
import platform
import sys
import time
from importlib import resources
from pathlib import Path

from twr.analysis.claims import CLAIMS, DEPENDS_ON, judge_all
from twr.design import DEFAULT_THETA_TILDE_DEG, LQR_BASE_WEIGHTS, lfb_gains
from twr.experiments import (
    NAMES,
    ORDER,
    ExperimentResult,
    code_version,
    draw_figures,
    get,
    run_experiment,
)
from twr.params import finite_real, preset
from twr.plants import PAPER, get_plant
from twr.report.html import CSS, table_cell, to_html
from twr.util.outputs import check_output_folder, command_set, locked
from twr.util.progress import Progress
from twr.util.provenance import git_commit
from twr.util.serialise import value_text, write_json

__all__ = [
    "reproduce",
    "Progress",
    "CHOICES",
    "web_link",
    "WEB_PARAMETERS",
    "errata_markdown",
    "write_report",
]

#: What a reproduce folder holds (a folder of these only is a previous output of it).
REPORT_NAMES = ("cache", "figures", "report.html", "report.md", "metrics.json")

#: The choices the paper leaves open, stated in the report.
CHOICES = (
    (
        "Plant",
        "Every reproduction of the paper runs on its plant, eqs. 1-2 as printed (`plant = "
        '"paper"` in each scenario file): the wheel torque does not act on the body. On a '
        "real robot the motor pushes back on the body (the reaction plant, "
        "docs/reaction-plant.md); experiments M and F run both plants, H (the hobby robot) "
        "runs the reaction plant, and `twr simulate --plant reaction` runs it.",
    ),
    (
        "Speed reference (E1)",
        "0.5 m/s (the paper gives no value); the comparisons use 0 m/s, as "
        "the paper starts every state but the pitch at zero.",
    ),
    (
        "LFB gains",
        "Two sets, both certifying the initial pitch (θ̃ = 86° for 85°, 87° for 86°): "
        "'designed' = twr.design.design_lfb, a triple linear pole at the rate bound "
        "√(g/l)/(√(3(1+a)) tan θ̃); 'paper' = the paper's scaling kv = 1, kw = 1/(1+a)², "
        "with the kd "
        "that makes its slowest mode fastest.",
    ),
    (
        "LQR weights",
        "Q = diag(q_speed, q_pitch, q_rate) on (ẋ − ẋref, θ, θ̇), R = r on the torque; "
        "baseline (1 (m/s)⁻², 10⁴ rad⁻², 1 (rad/s)⁻², 10⁻² (N m)⁻²) by Bryson's rule "
        "(1 m/s, 0.01 rad, "
        "1 rad/s, 10 N m). C1 tunes q_speed, C3 tunes r.",
    ),
    (
        "Settling time",
        "2 % band: of the initial distance for the pitch, of the peak excursion for "
        "a signal that starts on its target (the speed). 'Loop settling time' = the later of pitch "
        "and speed (every state settled); C1 matches that, and also reports the pitch-only times.",
    ),
    (
        "Converged",
        "At the horizon inside |θ| < 2°, |θ̇| < 10°/s, |ẋ − ẋref| < 0.5 m/s; 'in "
        "transit' = did not fall but not yet inside; 'failed' = fell (|θ| ≥ 90°), reached the LFB "
        "singularity guard or became non-finite.",
    ),
    (
        "Integration",
        "Fixed-step RK4 at dt = 2 ms (4–5 ms in --quick), the law evaluated at every "
        "stage (continuous control), no torque limit unless stated.",
    ),
)

#: Root of the interactive page in the report's links: relative to the server, so that the links
#: work on whatever port ``twr web --report DIR`` serves the report and the page.
WEB_ADDRESS = "/"

#: Query parameters of the interactive page used by the report's links (the page's full list
#: is in docs/web.md): name -> meaning.
WEB_PARAMETERS = {
    "ctrl": "robots shown: both, lfb or lqr",
    "pitch0": "initial pitch, deg",
    "speed_ref": "speed reference, m/s",
    "k1": "LFB k1 (certified tilt arccos(1/sqrt(k1)))",
    "kd": "LFB kd",
    "kv": "LFB kv",
    "kw": "LFB kw",
    "lqr_q": "LQR Q diagonal on (speed error, pitch, pitch rate)",
    "lqr_r": "LQR torque weight R, (N m)^-2",
    "torque_limit": "wheel torque limit, N m (absent: none)",
    "plant": "plant: paper (eqs. 1-2) or reaction (the body feels -T)",
}


#: The page's parameters whose values are words, not numbers.
TEXT_PARAMETERS = ("ctrl", "plant")


def web_link(**query) -> str:
    """A link to the interactive page served by ``twr web`` (names of
    :data:`WEB_PARAMETERS`, values at full precision)."""
    unknown = set(query) - set(WEB_PARAMETERS)
    if unknown:
        raise ValueError(f"unknown page parameters {sorted(unknown)}")
    parts = []
    for k, v in query.items():
        if k not in TEXT_PARAMETERS:  # a number (or numbers) of the page
            for x in v if isinstance(v, list | tuple) else [v]:
                finite_real(x, k)
        if isinstance(v, list | tuple):
            v = ",".join(f"{x:.17g}" for x in v)
        elif isinstance(v, float):
            v = f"{v:.17g}"
        parts.append(f"{k}={v}")
    return WEB_ADDRESS + "?" + "&".join(parts)


def errata_markdown() -> str:
    """The errata table: docs/errata.md of the source tree, or the copy shipped in the
    package."""
    root = Path(__file__).resolve().parents[3]
    doc = root / "docs" / "errata.md"
    if doc.is_file():
        return doc.read_text()
    try:
        return resources.files("twr").joinpath("_shipped", "errata.md").read_text()
    except (FileNotFoundError, ModuleNotFoundError):
        return "# Errata\n\n(docs/errata.md not found)\n"


def _flat(d: dict, prefix: str = "") -> list[tuple[str, str]]:
    rows = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            rows += _flat(v, key + ".")
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            # tables (LQR families, front placements, trade-off rows): one block per row
            for i, x in enumerate(v):
                name = x.get("family") or x.get("label") or x.get("theta_tilde_deg", i)
                rows += _flat(x, f"{key}[{name}].")
        elif isinstance(v, list):
            if len(v) <= 6 and all(isinstance(x, int | float | str) for x in v):
                rows.append((key, ", ".join(value_text(x, key=key) for x in v)))
        else:
            rows.append((key, value_text(v, key=key)))
    return rows


def _section_links(name: str, scenario: dict) -> list[tuple[str, str]]:
    """(label, link) pairs that open the experiment's start in the page, with the LFB gains
    written out (so that both gain sets of the report can be shown) and the baseline LQR."""
    plant = scenario.get("robot", {}).get("plant")
    if name == "M":  # both plants: the page's reaction plant from the paper's starts
        return [
            (
                f"{start:g}° on the reaction plant: the re-derived LFB vs that plant's LQR",
                web_link(ctrl="both", plant="reaction", pitch0=float(start)),
            )
            for start in scenario.get("run", {}).get("pitch0_deg", ())
        ]
    if plant is None or get_plant(plant) is not PAPER:
        return []  # F's friction and H's motors are not on the page, H reaction
    run = scenario.get("run", {})
    params = preset(scenario.get("robot", {}).get("preset", "paper"))
    tt = math.radians(
        float(scenario.get("lfb", {}).get("theta_tilde_deg", DEFAULT_THETA_TILDE_DEG))
    )
    w = LQR_BASE_WEIGHTS
    base = dict(
        ctrl="both",
        pitch0=float(run.get("pitch0_deg", 28.0)),
        speed_ref=float(run.get("speed_ref_m_s", 0.0)),
        lqr_q=(w["q_speed"], w["q_pitch"], w["q_rate"]),
        lqr_r=w["r"],
    )
    links = []
    for label, preset_name in (
        ("designed LFB gains", "designed"),
        ("paper-scaling LFB gains", "paper"),
    ):
        if preset_name == "paper" and name not in ("E1", "C2"):
            continue
        gains = lfb_gains(params, preset_name, tt)
        g = dict(k1=gains.k1, kd=gains.kd, kv=gains.kv, kw=gains.kw)
        links.append((f"{label} vs the baseline LQR", web_link(**base, **g)))
    return links


def _row(*cells) -> str:
    """One row of a Markdown table, each cell escaped (a ``|`` in a value stays in its cell)."""
    return "| " + " | ".join(table_cell(c) for c in cells) + " |"


def write_report(
    results: dict[str, ExperimentResult],
    out: Path,
    *,
    quick: bool,
    runtime_s: float,
    errors: dict[str, str] | None = None,
    progress: Progress | None = None,
) -> dict:
    """Draw the figures and write report.md, report.html and metrics.json; return the
    metrics document."""
    out = Path(out)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    errors = errors or {}
    figures, figure_errors = _draw_all(results, progress)
    claims = judge_all({name: r.metrics for name, r in results.items()}, errors)
    doc = _metrics_document(results, claims, quick, runtime_s, errors, figure_errors)
    write_json(out / "metrics.json", doc, indent=1)
    md = _report_head(doc, claims, quick, runtime_s, errors, figure_errors)
    html_md = list(md)
    for name in (n for n in ORDER if n in results):
        md_sec, html_sec = _experiment_section(name, results[name], figures, figure_errors, figdir)
        md += md_sec
        html_md += html_sec
    web = _web_links_section()
    md += web
    html_md += web[len(web) - len(WEB_PARAMETERS) - 6 :]
    (out / "report.md").write_text("\n".join(md) + "\n")
    body = to_html("\n".join(html_md))
    page = (
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>twr reproduction"
        f"</title><style>{CSS}</style></head><body>{body}</body></html>\n"
    )
    (out / "report.html").write_text(page)
    return doc


def _draw_all(results: dict, progress: Progress | None) -> tuple[dict, dict]:
    """Every experiment's figures (name -> [(file, png, caption)]) and the errors of those
    that could not be drawn."""
    figures, figure_errors = {}, {}
    for name in (n for n in ORDER if n in results):
        if progress:
            progress.note(f"figures of {name}")
        figures[name], error = draw_figures(results[name])
        if error:
            figure_errors[name] = error
    return figures, figure_errors


def _metrics_document(results, claims, quick, runtime_s, errors, figure_errors) -> dict:
    """The metrics.json document: the run, every experiment's metrics and the claims."""
    return {
        "generated": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "quick": quick,
        "runtime_s": runtime_s,
        "code_version": code_version(),
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "errors": errors,
        "figure_errors": figure_errors,
        "experiments": {
            n: {
                "metrics": r.metrics,
                "meta": {k: v for k, v in r.meta.items() if k != "scenario"},
                "scenario": r.meta.get("scenario"),
            }
            for n, r in results.items()
        },
        "claims": [
            {
                k: c[k]
                for k in ("id", "claim", "measured", "verdict", "rule", "source", "depends_on")
            }
            for c in claims
        ],
    }


def _report_head(doc, claims, quick, runtime_s, errors, figure_errors) -> list[str]:
    """The report's lines before the experiments: title, failures, claims, rules, choices
    and errata."""
    md = [
        f"# Reproduction of “Nonlinear Control Design Using Lyapunov Function for Two-Wheeled "
        f"Mobile Robots”{' (quick mode)' if quick else ''}",
        "",
        f"Generated {doc['generated']} by `twr reproduce{' --quick' if quick else ''}` in "
        f"{runtime_s:.1f} s (code version {doc['code_version']}"
        + (f", git commit {doc['git_commit']}" if doc["git_commit"] else "")
        + "). Every number below is in "
        "`metrics.json`; every verdict follows from those numbers by the rule shown next to "
        "it (`twr.analysis.claims`).",
        "",
    ]
    if quick:
        md += [
            "**Quick mode**: grids and horizons are shrunk so that CI runs every experiment; "
            "the numbers are not the reproduction. Run `twr reproduce` for the full one.",
            "",
        ]
    if errors:
        md += (
            ["## Experiments that failed", ""] + [f"- {n}: `{e}`" for n, e in errors.items()] + [""]
        )
    if figure_errors:
        md += ["## Figures that could not be drawn", ""]
        md += [f"- {n}: `{e}`" for n, e in figure_errors.items()] + [""]
    md += [
        "## Claims",
        "",
        "| id | the paper's claim | source | measured | verdict |",
        "|---|---|---|---|---|",
    ]
    md += [
        _row(f"`{c['id']}`", f"“{c['claim']}”", c["source"], c["measured"], c["verdict"])
        for c in claims
    ]
    md += ["", "### Verdict rules", "", "| id | rule | depends on |", "|---|---|---|"]
    md += [_row(f"`{r.id}`", r.rule, DEPENDS_ON[r.id]) for r in CLAIMS]
    md += ["", "## Choices where the paper is vague", "", "| what | choice |", "|---|---|"]
    md += [_row(a, b) for a, b in CHOICES]
    errata = errata_markdown().splitlines()
    md += ["", "## Errata", ""] + [
        ("###" + ln[1:] if ln.startswith("# ") else ln) for ln in errata[1:]
    ]
    return md


def _experiment_section(name, r, figures, figure_errors, figdir) -> tuple[list, list]:
    """One experiment's section, for report.md (figures as files written to ``figdir``) and
    for report.html (figures embedded)."""
    exp = get(name)
    where = exp.paper if exp.paper.startswith("beyond") else f"paper: {exp.paper}"
    section = [f"## {name} ({NAMES[name]}): {exp.title} ({where})", ""]
    md_sec, html_sec = list(section), list(section)
    if name in figure_errors:
        md_sec += [f"Its figures could not be drawn: `{figure_errors[name]}`.", ""]
        html_sec += md_sec[len(section) :]
    for fname, png, caption in figures[name]:  # embedded from memory, never read back
        (figdir / fname).write_bytes(png)
        data = base64.b64encode(png).decode()
        md_sec += [f"![{name}](figures/{fname})", "", f"*{caption}*", ""]
        html_sec += [f"![{name}](data:image/png;base64,{data})", "", caption, ""]
    links = _section_links(name, r.meta.get("scenario", {}))
    tail = [
        "Open in the interactive page (start `twr web` first): "
        + " · ".join(f"[{label}]({link})" for label, link in links),
        "",
        f"Computed in {r.meta.get('seconds', float('nan')):.1f} s"
        f"{' (reused from the cache)' if r.meta.get('cached') else ''}"
        f"{' (' + r.meta['cache_note'] + ')' if r.meta.get('cache_note') else ''}.",
        "",
        "| metric | value |",
        "|---|---|",
    ]
    tail += [_row(f"`{k}`", v) for k, v in _flat(r.metrics)]
    return md_sec + tail + [""], html_sec + tail + [""]


def _web_links_section() -> list[str]:
    """How the report's links reach the interactive page, and the parameters they set."""
    md = [
        "## Links to the interactive page",
        "",
        "The links above open the interactive page when this report is served with it: "
        "`twr web --report FOLDER` (FOLDER is this report's folder; any `--port`), then open "
        "the report address that command prints. Parameters they set (all of the page's are "
        "listed in the twr documentation, docs/web.md):",
        "",
        "| parameter | meaning |",
        "|---|---|",
    ]
    return md + [_row(f"`{k}`", v) for k, v in WEB_PARAMETERS.items()]


def reproduce(
    out: str | Path = "results",
    *,
    quick: bool = False,
    use_cache: bool = True,
    names=ORDER,
    progress: bool = True,
) -> dict:
    """Run (or reuse) every experiment, then write the report under ``out``. A failing
    experiment is recorded in ``errors`` and the others still run and are reported. One run
    at a time per folder (:func:`twr.util.outputs.locked`: a second one raises FolderBusy), and
    the report's files replace the previous ones together (:func:`twr.util.outputs.output_set`)."""
    out = Path(out)
    check_output_folder(out, "reproduce", REPORT_NAMES)  # before the lock creates it
    with locked(out):
        return _reproduce(out, quick, use_cache, names, progress)


def _reproduce(out: Path, quick: bool, use_cache: bool, names, progress: bool) -> dict:
    start = time.perf_counter()
    bar = Progress(len(names) + 1, enabled=progress)
    version = code_version()
    results, errors = {}, {}
    for name in names:
        bar.note(f"running {name}")
        try:
            results[name] = run_experiment(
                name, quick=quick, out=out, use_cache=use_cache, version=version
            )
        except Exception as exc:  # reported, and the other experiments still run
            errors[name] = f"{type(exc).__name__}: {exc}"
        note = results[name].meta.get("cache_note") if name in results else None
        if note:  # on a line of its own, after the bar
            sys.stderr.write(("\n" if bar.enabled else "") + f"{name}: {note}\n")
        bar.update(
            f"{name} {'cached' if name in results and results[name].meta.get('cached') else 'done'}"
        )
    with command_set(out, "reproduce", REPORT_NAMES) as staging:  # replaces the previous set
        doc = write_report(
            results,
            staging,
            quick=quick,
            runtime_s=time.perf_counter() - start,
            errors=errors,
            progress=bar,
        )
    bar.update("report written")
    bar.close()
    doc["out"] = os.fspath(out)
    return doc
