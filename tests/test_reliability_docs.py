"""docs/reliability.md states the rules the code enforces: input ranges, option bounds, the
one writer and the fingerprint."""
from pathlib import Path

from ncgrasp.experiments.campaign import fingerprint
from ncgrasp.experiments.cli import full_parser
from ncgrasp.experiments.options import bounds_markdown
from ncgrasp.models import fileio
from ncgrasp.planning.metric import friction
from ncgrasp.planning.grasp import mesh_checks
from ncgrasp.planning.metric.wrench_space import MAX_LINF_CANDIDATES, linf_candidates
from ncgrasp.station.scenario import ranges_markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"
#: the generated bounds table, a page of its own
BOUNDS_DOC = DOC.with_name("reliability_bounds.md")


def test_the_scenario_ranges_table_is_the_codes():
    text = DOC.read_text()
    table = text.split("<!-- ranges:begin -->\n", 1)[1].split("\n<!-- ranges:end -->", 1)[0]
    assert table == ranges_markdown()


def test_stated_limits_are_the_codes():
    text = DOC.read_text()
    assert (mesh_checks.MIN_EXTENT_M, mesh_checks.MAX_EXTENT_M) == (0.005, 0.5) and "**5 mm to 0.5 m**" in text
    assert f"**[{friction.MIN_EDGES_3D}, {friction.MAX_EDGES_3D}]**" in text
    assert f"{MAX_LINF_CANDIDATES:,}" in text
    for n, m in [(3, 8), (3, 40), (3, 64), (4, 16), (4, 32), (5, 8), (6, 8)]:
        assert f"| {n} × {m}" in text and f"| {linf_candidates([m] * n):,} |" in text


def _between(text: str, name: str) -> str:
    return text.split(f"<!-- {name}:begin -->\n", 1)[1].split(f"\n<!-- {name}:end -->", 1)[0]


def test_the_bounds_table_is_the_option_kinds_of_every_subcommand():
    assert _between(BOUNDS_DOC.read_text(), "bounds") == bounds_markdown(full_parser())


def test_the_one_writer_and_the_fingerprint_are_described_as_coded():
    text = DOC.read_text()
    writer = text.split("## One writer", 1)[1].split("\n## ", 1)[0]
    for name in ("write_atomic", "write_json", "replace_atomic", "savefig_atomic", "move_into_place", "open_append",
                 "NotRegularFileError"):
        assert name in fileio.__all__ and f"`{name}`" in writer, name
    code = text.split("- the code: package version and `source_sha256`", 1)[1].split("\n- ", 1)[0]
    assert all(f"`{s}`" in code for s in fingerprint.SOURCE_SUFFIXES)
    assert code.count("`.") == len(fingerprint.SOURCE_SUFFIXES)  # and no other kind of file
    assert fingerprint.INFO_KEYS == {"code": ("git_commit", "source_files")} and "`git_commit`" in code
