"""``report.html``: built from a recorded campaign (station-shaped fake trials)
with a hold-test directory; in headless Chromium it loads without console
errors, warnings or exceptions, requests nothing but local files, every
replay link resolves, and the screenshot is not blank; ``--report-only``
regenerates it byte for byte.  Plus the page's pieces: ROC points, the
Markdown subset, the hold section."""
import html.parser
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

from ncgrasp.experiments.campaign.html_report import load_hold, markdown_to_html
from ncgrasp.experiments.campaign.record import parse_record_spec
from ncgrasp.experiments.campaign.report_plots import roc_points
from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

from headless_chromium import find_chromium, image_stats, load_page

FAKE = "campaign_fakes:station_like_trial"
HOLD_MD = """# Hold test

Disturbance forces in **14 directions** until slip; `mu = 0.8`.

| grasp | held (N) | slip dir |
|---|---|---|
| duck/nc/3 | 4.2 | +x |
| <script>alert(1)</script> | 1.0 | -z |

- one bullet
- another
"""


def _cfg(out, **kw):
    base = dict(objects=("duck", "bottle"), planners=("nc", "random"), n_trials=6, master_seed=2,
                out=Path(out), workers=2, trial_fn=FAKE, timeout_s=60.0,
                record=parse_record_spec("first:1,fail_sliding:2,success_sliding:1"))
    return CampaignConfig(**(base | kw))


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    hold = root / "hold"
    hold.mkdir()
    (hold / "summary.md").write_text(HOLD_MD)
    (hold / "hold.jsonl").write_text('{"grasp": "duck/nc/3", "held_N": 4.2, "direction": [1, 0, 0]}\n'
                                     "this line is torn\n"
                                     '{"grasp": "bottle/nc/1", "held_N": 2.5, "pinned": true}\n')
    out = root / "out"
    run = run_campaign(_cfg(out, hold_dir=hold), progress=False)
    return out, hold, run


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.hrefs, self.svgs, self.scripts_src, self.tables = [], 0, [], 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "a" and "href" in a:
            self.hrefs.append(a["href"])
        if tag == "svg":
            self.svgs += 1
        if tag in ("script", "img", "link", "iframe") and (a.get("src") or a.get("href")):
            self.scripts_src.append(a.get("src") or a.get("href"))
        if tag == "table":
            self.tables += 1


def test_report_structure_links_and_hold_section(campaign):
    out, _, run = campaign
    page = (out / "report.html").read_text()
    p = _Links()
    p.feed(page)
    assert p.scripts_src == []            # nothing loaded from elsewhere: inline CSS/JS/SVG only
    assert p.svgs >= 3                    # outcome bars, slip, ROC
    replays = sorted(h for h in p.hrefs if h.startswith("replays/"))
    on_disk = sorted(q.relative_to(out).as_posix() for q in (out / "replays").rglob("*.html"))
    assert replays == on_disk and len(replays) >= 4
    assert all(h.startswith("#s") for h in p.hrefs if not h.startswith("replays/"))
    # one table row per recorded trial, with its seed
    rows = {r["trial_id"]: r for r in run.rows}
    for h in replays:
        tid = h[len("replays/"):-len(".html")]
        assert f">{tid}</a>" in page and f"<td>{rows[tid]['seed']}</td>" in page
    # the paper's numbers beside ours, the hold summary (escaped) and its log table
    assert "7/10" in page and "Liu et al." in page
    assert "<b>14 directions</b>" in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "<script>alert" not in page
    assert "3 rows" not in page and "2 rows, 1 unreadable line(s) skipped" in page
    assert page.count("n/a") >= len(replays)  # the fake trials carry no `pinned` flag


def test_report_in_headless_chromium(campaign):
    exe = find_chromium()
    if exe is None:
        pytest.skip(reason="chromium is not installed and could not be installed with apt-get")
    out, _, _ = campaign
    page = out / "report.html"
    rep = load_page(exe, page.as_uri(), width=1250, height=2400, attribute="data-report-ready")
    assert rep.problems() == [], rep.problems()
    assert rep.console == []
    assert rep.attribute == "1", "the page's script did not run to its end"
    assert rep.requests and all(u.startswith(("file:", "data:", "about:")) for u in rep.requests), rep.requests
    targets = {Path(unquote(urlparse(u).path)) for u in rep.links if not urlparse(u).fragment}
    assert targets and all(t.is_file() for t in targets), [t for t in targets if not t.is_file()]
    assert targets == set((out / "replays").rglob("*.html"))
    img = image_stats(rep.screenshot)
    colors = np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert img.std() > 0.05 and len(colors) > 50, "blank page"
    # the figures are drawn: the outcome colours (success green) appear in the picture
    green = (np.abs(img - np.array([0x2e, 0x7d, 0x32]) / 255).sum(axis=-1) < 0.06).mean()
    assert green > 0.001


def test_report_only_regenerates_the_same_page(campaign, tmp_path):
    out, hold, _ = campaign
    work = tmp_path / "copy"
    shutil.copytree(out, work)
    (work / "report.html").unlink()
    run_campaign(_cfg(work, report_only=True, record=None, hold_dir=hold), progress=False)
    assert (work / "report.html").read_bytes() == (out / "report.html").read_bytes()


def test_report_without_results_replays_or_hold(tmp_path):
    """Rows without a station result (plain fake trials): the page still renders."""
    run = run_campaign(_cfg(tmp_path, trial_fn="campaign_fakes:fake_trial", record=None), progress=False)
    page = (tmp_path / "report.html").read_text()
    assert "No replay was recorded" in page and "Hold test" not in page
    assert "No trial closed the hand." in page
    assert len(run.rows) == 24


def test_roc_points_analytic():
    fpr, tpr = roc_points([0.9, 0.8, 0.3, 0.1], [True, True, False, False])
    assert list(zip(fpr, tpr)) == [(0, 0), (0, 0.5), (0, 1), (0.5, 1), (1, 1)]
    # ties are one step: all four tied -> straight from (0, 0) to (1, 1)
    fpr, tpr = roc_points([0.5] * 4, [True, False, True, False])
    assert list(zip(fpr, tpr)) == [(0, 0), (1, 1)]
    # missing scores are left out; one class only -> no curve
    fpr, tpr = roc_points([None, 0.2, 0.7, float("nan")], [True, False, True, False])
    assert list(zip(fpr, tpr)) == [(0, 0), (0, 1), (1, 1)]
    assert roc_points([0.1, 0.2], [True, True]) is None
    # area under the step curve equals the Mann-Whitney AUC
    rng = np.random.default_rng(1)
    s, y = rng.random(40), rng.random(40) < 0.4
    fpr, tpr = roc_points(list(s), list(y))
    area = float(np.sum(np.diff(fpr) * tpr[1:]))
    pos, neg = s[y], s[~y]
    assert area == pytest.approx(np.mean(pos[:, None] > neg[None, :]))


def test_markdown_subset_escapes_everything_else():
    h = markdown_to_html("## Title <b>\n\ntext with `code` and **bold** & <i>\n\n| a | b |\n|---|---|\n| 1 | <x> |\n")
    assert "<h4>Title &lt;b&gt;</h4>" in h
    assert "<code>code</code>" in h and "<b>bold</b>" in h and "&amp; &lt;i&gt;" in h
    assert "<th>a</th>" in h and "&lt;x&gt;" in h and "---" not in h


def test_hold_dir_errors_and_missing_log(tmp_path):
    with pytest.raises(UsageError, match="is not a directory"):
        load_hold(tmp_path / "nope")
    with pytest.raises(UsageError, match="no summary.md"):
        load_hold(tmp_path)
    (tmp_path / "summary.md").write_text("# only a summary\n")
    sec = load_hold(tmp_path)
    assert not sec.has_log and sec.rows == []
    from ncgrasp.experiments.campaign.html_report import _hold_html

    assert "No hold.jsonl" in _hold_html(sec) and "only a summary" in _hold_html(sec)
