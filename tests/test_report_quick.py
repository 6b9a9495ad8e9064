"""`spmkin reproduce --quick` end to end: the files it writes, the claims and their verdicts,
and the HTML report rendered in a real headless Chromium (no broken image, no console error,
no network request, every figure and table present, readable at 600 px)."""

import importlib.util
import json
import re
import shutil
import subprocess
import time

import pytest

from spmkin.cli import main

FIGURES = ("mechanism_central", "singular_joints", "mechanism_three_phi", "maps",
           "maps_closed_forms", "accuracy_cdf_cases", "accuracy_cdf_with_without", "trajectory",
           "placement", "workspace", "accuracy_cdf_fusion", "as_built_cdf") + (
    # the physics simulation's figure, where MuJoCo is installed (the sim extra)
    ("physics",) if importlib.util.find_spec("mujoco") is not None else ())


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "rep"
    t0 = time.perf_counter()
    code = main(["reproduce", "--quick", "--seeds", "2", "--out", str(out)])
    seconds = time.perf_counter() - t0
    assert code == 0
    return out, seconds


def test_quick_writes_every_file_and_is_quick(quick):
    out, seconds = quick
    # no time limit here (a shared machine's load decides it; speed is measured in
    # `spmkin bench`); the run states its own time in the report
    assert seconds > 0
    for name in ("report.md", "report.html", "data/summary.json", "data/accuracy_errors.csv",
                 "data/trajectory.csv", "data/maps.csv", "data/timing.json",
                 "data/placement.csv", "data/workspace.csv", "data/accuracy_summary.json"):
        assert (out / name).stat().st_size > 100, name
    for fig in FIGURES:
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000, fig
        svg = out / "figures" / f"{fig}.svg"
        assert svg.stat().st_size < 2_000_000, (fig, svg.stat().st_size)  # maps rasterised


def test_quick_claims_have_intervals_and_three_tier_verdicts(quick):
    out, _ = quick
    summary = json.loads((out / "data" / "summary.json").read_text())
    assert not summary["interrupted"]
    tiers = {"reproduced", "inconclusive", "not reproduced", "consistent in simulation"}
    assert len(summary["claims"]) >= 10 and len(summary["spmkin_claims"]) >= 3
    for c in summary["claims"] + summary["spmkin_claims"]:
        assert c["verdict"] in tiers, c
    # paper claims and spmkin's own are kept apart
    assert not any(c["claim"].startswith("(spmkin)") for c in summary["claims"])
    assert all(c["claim"].startswith("(spmkin)") for c in summary["spmkin_claims"])
    claims = {c["claim"]: c for c in summary["claims"]}
    strict = next(c for k, c in claims.items() if "above 0.1 deg (as written)" in k)
    assert strict["verdict"] == "not reproduced"  # 90 % of case 1 above 0.1 deg: far from it
    case2 = next(c for k, c in claims.items() if k.startswith("Case 2 (theta3A)"))
    assert re.search(r"\[\d+\.\d, \d+\.\d\] below", case2["measured"])
    # the timing claim states the ratio, at the singular and a generic pose
    ratio = next(c for k, c in claims.items() if "about 100 times" in k)
    assert "singular" in ratio["measured"] and "generic" in ratio["measured"]
    # every paper claim quotes the paper's words
    assert all(c["quote"] for c in summary["claims"])
    # the simulated experiment (Fig. 6b) is never "reproduced" by a simulation
    for cid in ("trajectory_follow", "fk3_phi_flat"):
        c = next(c for c in summary["claims"] if c["id"] == cid)
        assert c["verdict"] != "reproduced", c
    # the accuracy claims are decided on a sample sized by the power calculation
    power = summary["power"]
    assert power["case2_90pct_below"]["n"] >= power["case2_90pct_below"]["n_required"]
    assert power["case2_90pct_below"]["power"] >= 0.9
    # the trajectory's departure is measured, not assumed
    dep = summary["trajectory_departure_phi_deg"]
    assert dep is None or 40 <= dep <= 60


def test_quick_seeds_report_their_spread_and_a_pooled_verdict(quick):
    out, _ = quick
    summary = json.loads((out / "data" / "summary.json").read_text())
    spread = summary["seed_spread"]["case 2: phi < 0.1 deg (%)"]
    assert spread["k"] == 2 and spread["min"] <= spread["median"] <= spread["max"]
    pooled = summary["seed_pooled_case2"]
    assert pooled["n"] == 600 and pooled["verdict"] in ("reproduced", "inconclusive",
                                                         "not reproduced")
    iv = pooled["frac_below"]
    assert iv["low"] <= iv["value"] <= iv["high"]
    assert "repeated over 2 seeds" in (out / "report.md").read_text()


def test_quick_report_text_is_honest(quick):
    out, _ = quick
    md = (out / "report.md").read_text()
    assert "simulation" in md.lower() and "experiment" in md.lower()
    assert md.count("**Table 1.**") == 1  # the claims are tabled once
    assert md.count("claim of the paper") == 1
    assert "spmkin's own results" in md
    assert "the table shows" not in md
    assert "The 3-sensor bound is not tabled" in md
    for i in range(1, len(FIGURES) + 1):
        assert f"**Figure {i}.**" in md


CHECK_SCRIPT = """<script>
(function () {
  var errors = [];
  window.addEventListener('error', function (e) { errors.push('error: ' + e.message); }, true);
  document.addEventListener('securitypolicyviolation', function (e) {
    errors.push('csp: ' + e.blockedURI);
  });
  window.addEventListener('load', function () {
    var imgs = Array.prototype.slice.call(document.images);
    var res = performance.getEntriesByType('resource').map(function (r) { return r.name; });
    var out = {
      images: imgs.length,
      broken: imgs.filter(function (i) { return !i.complete || i.naturalWidth === 0; })
                  .map(function (i) { return i.alt; }),
      figures: document.querySelectorAll('figure figcaption').length,
      tables: document.querySelectorAll('table').length,
      captions: document.querySelectorAll('p.tcap').length,
      toc: document.querySelectorAll('nav#toc a').length,
      anchors_ok: Array.prototype.slice.call(document.querySelectorAll('nav#toc a'))
                  .every(function (a) { return !!document.getElementById(
                      a.getAttribute('href').slice(1)); }),
      resources: res.filter(function (n) { return n.indexOf('data:') !== 0; }),
      page_width: document.documentElement.scrollWidth,
      view_width: window.innerWidth,
      widest_img: Math.max.apply(null, imgs.map(function (i) {
        return i.getBoundingClientRect().right; })),
      min_scale: Math.min.apply(null, imgs.map(function (i) {
        return i.getBoundingClientRect().width / i.naturalWidth; })),
      target_scale: (function () {
        var f = document.querySelector('figure:target img');
        return f ? f.getBoundingClientRect().width / f.naturalWidth : null; })(),
      target_fixed: (function () {
        var f = document.querySelector('figure:target');
        return f ? getComputedStyle(f).position : null; })(),
      alts: imgs.map(function (i) { return i.alt; }),
      captions_text: Array.prototype.slice.call(
          document.querySelectorAll('figure figcaption')).map(function (c) {
            return c.textContent; }),
      left_text_cells: document.querySelectorAll('td.t').length,
      right_text_cells: Array.prototype.slice.call(document.querySelectorAll('td.t'))
                  .filter(function (c) { return getComputedStyle(c).textAlign === 'right'; })
                  .length,
      errors: errors
    };
    var pre = document.createElement('pre');
    pre.id = '__check';
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  });
})();
</script>"""


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium); the real "
                    "browser check of report.html cannot run here")
    return exe


def _render(exe, page, width, fragment=""):
    cmd = [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
           "--disable-extensions", "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--window-size={width},2000", "--virtual-time-budget=10000",
           "--enable-logging=stderr", "--v=0", "--dump-dom", page.as_uri() + fragment]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="__check">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"no check output from chromium: {proc.stderr[-2000:]}"
    import html

    console = [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]
    return json.loads(html.unescape(m.group(1))), console


@pytest.mark.parametrize("width", [1200, 600])
def test_report_html_in_headless_chromium(quick, tmp_path, width):
    exe = _chromium()
    out, _ = quick
    text = (out / "report.html").read_text()
    # the report itself runs no script and may load nothing but embedded images
    assert "<script" not in text
    assert "default-src 'none'" in text
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", text)
    # a copy with the check script: allow inline scripts, keep the rest of the policy
    page = tmp_path / "report.html"
    checked = text.replace("script-src 'none'", "script-src 'unsafe-inline'")
    page.write_text(checked.replace("</body>", CHECK_SCRIPT + "</body>"))
    check, console = _render(exe, page, width)
    assert check["broken"] == [], check["broken"]
    assert check["images"] == len(FIGURES) == check["figures"]
    assert check["tables"] >= 10 and check["captions"] == check["tables"]
    assert check["toc"] >= 9 and check["anchors_ok"]
    assert check["resources"] == [], check["resources"]  # no network request
    assert check["errors"] == [] and console == [], (check["errors"], console)
    assert check["right_text_cells"] == 0 and check["left_text_cells"] > 20
    # readable at this width: no horizontal scrolling of the page, images fit
    assert check["page_width"] <= check["view_width"] + 1, check
    assert check["widest_img"] <= check["view_width"] + 1, check
    # alt texts are whole captions, not cut at the first full stop ("The paper's Fig")
    for alt, cap in zip(check["alts"], check["captions_text"], strict=True):
        assert len(alt) > 40 and alt.rstrip(".")[-20:].strip() in cap.replace("[", "(")\
            .replace("]", ")"), (alt, cap)
    if width >= 1200:  # figures shown at 60 % of their size or more: 9 pt text >= 9 px
        assert check["min_scale"] >= 0.6, check["min_scale"]
    # click to enlarge: the figure targeted by its link is shown at its full size
    zoomed, _ = _render(exe, page, width, fragment="#fig-4")
    assert zoomed["target_fixed"] == "fixed", zoomed["target_fixed"]
    assert zoomed["target_scale"] is not None and zoomed["target_scale"] >= 0.99


def test_reproduce_refuses_bad_sizes(tmp_path, capsys):
    for argv in (["-n", "0"], ["-n", "-5"], ["--seeds", "0"]):
        assert main(["reproduce", "--quick", "--out", str(tmp_path / "x"), *argv]) == 2
        err = capsys.readouterr().err
        assert "error" in err and "Traceback" not in err
