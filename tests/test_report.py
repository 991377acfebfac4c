"""The report: every section, no network, claims derived from the metrics by the rules."""

import copy
import json
import re

import pytest

from twr.analysis.claims import CLAIMS, VERDICTS, judge_all
from twr.cli import main
from twr.experiments import NAMES, ORDER, get

REQUIRED_CLAIMS = {
    "e1_stabilises_from_85deg",
    "e1_settles_within_10s",
    "e1_tracks_speed",
    "c1_lfb_less_control_demand",
    "c1_lfb_higher_ise",
    "c2_linear_fails_from_28deg",
    "c3_lfb_smoother_torque",
    "c3_linear_oscillates",
    "robust_mass_50_100kg",
    "robust_inertia_0_05_1_35",
    "robust_com_height_0_1_1m",
    "region_computable",
    "region_lqr_not_computable",
}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
    return out


def test_reproduce_writes_every_file(report):
    for name in ("report.html", "report.md", "metrics.json"):
        assert (report / name).stat().st_size > 0
    assert list((report / "figures").glob("*.png"))


def test_metrics_json_has_every_required_claim_with_a_valid_verdict(report):
    doc = json.loads((report / "metrics.json").read_text())
    claims = {c["id"]: c for c in doc["claims"]}
    assert REQUIRED_CLAIMS <= set(claims)
    for c in claims.values():
        assert set(c) >= {"id", "claim", "measured", "verdict"}
        assert c["verdict"] in VERDICTS
        assert c["depends_on"], f"{c['id']} does not say what it depends on"
    assert set(doc["experiments"]) == set(ORDER)


def test_report_has_every_section_and_opens_offline(report):
    page = (report / "report.html").read_text()
    for heading in ["Claims", "Verdict rules", "Errata", "Choices where the paper is vague"]:
        assert f">{heading}</h" in page
    for name in ORDER:  # each section named by its id and by what it does
        assert f"{name} ({NAMES[name]}): {get(name).title}" in page
    # self-contained: no external scripts, styles or images; figures are data URIs
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)=['"]?https?:""", page)
    assert "<script" not in page
    imgs = re.findall(r"<img [^>]*src=['\"]([^'\"]+)['\"]", page)
    assert imgs and all(src.startswith("data:image/png;base64,") for src in imgs)
    md = (report / "report.md").read_text()
    assert "| `region_computable` |" in md and "figures/" in md


def test_every_table_row_has_the_columns_of_its_header(report):
    """A value holding a pipe (the Choices table's |θ| < 2°) stays in its cell."""
    page = (report / "report.html").read_text()
    tables = re.findall(r"<table>(.*?)</table>", page, re.S)
    assert len(tables) >= 5
    for table in tables:
        counts = {
            len(re.findall(r"<t[hd][ >]", row))
            for row in re.findall(r"<tr>(.*?)</tr>", table, re.S)
        }
        assert len(counts) == 1, counts
    choices = page[page.index(">Choices where the paper is vague<") :]
    assert "|θ| &lt; 2°" in choices.split("</table>")[0]


def test_claims_table_is_derived_from_the_metrics(report):
    """Changing a metric changes the verdict its rule gives."""
    doc = json.loads((report / "metrics.json").read_text())
    metrics = {n: e["metrics"] for n, e in doc["experiments"].items()}
    base = {c["id"]: c["verdict"] for c in judge_all(metrics)}
    assert base == {c["id"]: c["verdict"] for c in doc["claims"]}

    m = copy.deepcopy(metrics)

    def verdict(claim):
        return {c["id"]: c["verdict"] for c in judge_all(m)}[claim]

    # the 10 s verdict rests on the settling search
    fast = {"theta_tilde_deg": 86.0, "kd": 1.0, "kw": 1.0}
    m["SS"]["fastest"]["loop"] = {**fast, "loop_settling_s": 5.0, "pitch_settling_s": 4.0}
    assert verdict("e1_settles_within_10s") == "holds"
    m["SS"]["fastest"]["loop"] = None
    m["SS"]["fastest"]["pitch"] = {**fast, "pitch_settling_s": 50.0, "loop_settling_s": None}
    assert verdict("e1_settles_within_10s") == "does not hold"

    # the ISE verdict counts the matched LQR families it holds against
    row = {"matched": True, "peak_torque_ratio_lfb_over_lqr": 1.0}
    row["torque_energy_ratio_lfb_over_lqr"] = 1.0
    for ratios, expected in (
        ((2.0, 2.0), "holds"),
        ((2.0, 0.5), "partly"),
        ((0.5, 0.5), "does not hold"),
    ):
        m["C1"]["families"] = [
            {**row, "family": f"f{i}", "ise_ratio_lfb_over_lqr": x} for i, x in enumerate(ratios)
        ] + [{"family": "unmatched", "matched": False}]
        assert verdict("c1_lfb_higher_ise") == expected

    m["S"]["roa"]["lfb"]["certified_failed"] = 1
    assert {c["id"]: c["verdict"] for c in judge_all(m)}["region_computable"] == "does not hold"


def test_every_rule_states_its_threshold():
    assert {r.id for r in CLAIMS} >= REQUIRED_CLAIMS
    for r in CLAIMS:
        assert r.rule and r.claim and r.needs


def test_experiment_command_prints_metrics(capsys):
    assert main(["experiment", "c3", "--quick"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["name"] == "C3" and out["metrics"]["matching"]["matched"]
    assert main(["experiment", "nope"]) == 2


def _set(path: str, value):
    """A mutation: set the metric at the dotted ``path`` (``*``: every table at that level,
    or every row of a list)."""

    def apply(m):
        def walk(node, keys):
            head, *rest = keys
            if isinstance(node, list):
                targets = range(len(node))
            elif head == "*":
                targets = [k for k, v in node.items() if isinstance(v, dict)]
            else:
                targets = [head]
            for key in targets:
                if rest:
                    walk(node[key], rest)
                else:
                    node[key] = value

        walk(m, path.split("."))

    return apply


def _c3(**values):
    """Mutations of every C3 family (all matched): the LFB's and the LQR's torque total
    variation (tv), torque and pitch sign changes (osc, pitch)."""
    keys = {"tv": "torque_total_variation_Nm", "osc": "torque_oscillations"}
    keys["pitch"] = "pitch_oscillations"
    out = [_set("C3.families.*.matched", True)]
    for name, value in values.items():
        who, what = name.split("_")
        out.append(_set(f"C3.families.*.{who}.{keys[what]}", value))
    return out


#: For every claim rule: mutations of the measured metrics that must give "holds" and ones
#: that must give "does not hold".
MUTATIONS = {
    "e1_stabilises_from_85deg": (
        [_set("E1.*.fell", False), _set("E1.*.converged", True)],
        [_set("E1.designed.fell", True)],
    ),
    "e1_settles_within_10s": (
        [_set("SS.fastest.loop", {"loop_settling_s": 5.0, "pitch_settling_s": 3.0,
                                  "theta_tilde_deg": 86.0, "kd": 1.0, "kw": 1.0})],
        [_set("SS.fastest.loop", None), _set("SS.fastest.pitch", None)],
    ),
    "e1_tracks_speed": (
        [_set("E1.*.final_speed_error_m_s", 0.0), _set("E1.*.peak_speed_error_m_s", 0.0)],
        [_set("E1.*.final_speed_error_m_s", 1.0)],
    ),
    "c1_lfb_less_control_demand": (
        [_set("C1.families.*.matched", True),
         _set("C1.families.*.peak_torque_ratio_lfb_over_lqr", 0.5),
         _set("C1.families.*.torque_energy_ratio_lfb_over_lqr", 0.5)],
        [_set("C1.families.*.matched", True),
         _set("C1.families.*.peak_torque_ratio_lfb_over_lqr", 2.0),
         _set("C1.families.*.torque_energy_ratio_lfb_over_lqr", 2.0)],
    ),
    "c1_lfb_higher_ise": (
        [_set("C1.families.*.matched", True), _set("C1.families.*.ise_ratio_lfb_over_lqr", 2.0)],
        [_set("C1.families.*.matched", True), _set("C1.families.*.ise_ratio_lfb_over_lqr", 0.5)],
    ),
    "c2_linear_fails_from_28deg": (
        [_set("C2.designed.linear.outcome", "failed"), _set("C2.paper.linear.outcome", "failed"),
         _set("C2.designed.lfb.outcome", "recovered"), _set("C2.paper.lfb.outcome", "recovered")],
        [_set("C2.designed.linear.outcome", "recovered"),
         _set("C2.paper.linear.outcome", "recovered")],
    ),
    "c3_lfb_smoother_torque": (
        _c3(lfb_tv=1.0, lfb_osc=0, lqr_tv=100.0, lqr_osc=5),
        _c3(lfb_tv=100.0, lfb_osc=5, lqr_tv=1.0, lqr_osc=0),
    ),
    "c3_linear_oscillates": (
        _c3(lfb_osc=0, lqr_osc=5, lfb_pitch=0, lqr_pitch=5),
        _c3(lfb_osc=5, lqr_osc=0, lfb_pitch=5, lqr_pitch=0),
    ),
    **{
        f"robust_{name}": (
            [_set(f"R.sweeps.{param}.locally_stable_fraction", 1.0),
             _set(f"R.sweeps.{param}.not_failed_fraction", 1.0)],
            [_set(f"R.sweeps.{param}.not_failed_fraction", 0.0)],
        )
        for name, param in (
            ("mass_50_100kg", "M"), ("inertia_0_05_1_35", "Ip"), ("com_height_0_1_1m", "l")
        )
    },
    "region_computable": (
        [_set("S.roa.lfb.certified_failed", 0), _set("S.counterexample.n_failed", 0)],
        [_set("S.roa.lfb.certified_failed", 1)],
    ),
    "region_lqr_not_computable": (
        [_set("S.sos.plants.*.lqr.verified", False)],
        [_set("S.sos.plants.*.lqr.verified", True),
         _set("S.sos.plants.*.lqr.certified_failed", 0)],
    ),
}  # fmt: skip


def test_every_claim_rule_follows_its_metrics_both_ways(report):
    """Each of the rules, not a sample of them: metrics set to one side of its threshold give
    "holds", to the other "does not hold"."""
    doc = json.loads((report / "metrics.json").read_text())
    metrics = {n: e["metrics"] for n, e in doc["experiments"].items()}
    assert set(MUTATIONS) == {r.id for r in CLAIMS}
    for claim_id, (to_hold, to_fail) in MUTATIONS.items():
        for mutations, verdict in ((to_hold, "holds"), (to_fail, "does not hold")):
            m = copy.deepcopy(metrics)
            for mutate in mutations:
                mutate(m)
            got = {c["id"]: c["verdict"] for c in judge_all(m)}[claim_id]
            assert got == verdict, (claim_id, verdict, got)


def test_the_reports_page_links_use_the_pages_settings_and_m_opens_the_reaction_plant():
    """Every parameter a report link may carry is a setting of the page (web/src/js/spec.js
    FIELDS, or an alias its parseQuery reads), and M's section opens the reaction plant from
    each of its starts."""
    import tomllib
    from pathlib import Path

    from twr.report import WEB_PARAMETERS, _section_links

    root = Path(__file__).resolve().parents[1]
    spec = (root / "web" / "src" / "js" / "spec.js").read_text()
    fields = set(re.findall(r"^  (\w+): (?:num\(|\{ type:)", spec, re.M))
    fields |= set(re.findall(r"key === '(\w+)'", spec))  # parseQuery's aliases (lqr_q)
    assert set(WEB_PARAMETERS) <= fields, set(WEB_PARAMETERS) - fields
    scenario = tomllib.loads(
        (root / "src" / "twr" / "experiments" / "scenarios" / "M.toml").read_text()
    )
    links = _section_links("M", scenario)
    assert len(links) == len(scenario["run"]["pitch0_deg"]) == 3
    assert all("plant=reaction" in url and "pitch0=" in url for _, url in links)
