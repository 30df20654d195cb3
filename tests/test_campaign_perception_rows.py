"""fail_perception in the paper-shaped table: counted under Fail (motion planning), shown apart."""
import csv
import io

from ncgrasp.experiments.campaign.report import COMBINED_PLANNING, summarize, table2_csv, table2_markdown


def _rows(cells):
    rows = []
    for (obj, planner), outcomes in cells.items():
        for i, o in enumerate(outcomes):
            rows.append({"trial_id": f"{obj}/{planner}/{i}", "object_name": obj, "planner": planner,
                         "outcome": o, "grasp_metrics": None})
    return rows


def test_fail_perception_counted_under_motion_planning_and_apart():
    rows = _rows({("duck", "nc"): ["success"] * 5 + ["fail_motion_planning"] * 2 + ["fail_perception"] * 3,
                  ("duck", "random"): ["success"] * 10})
    s = summarize(rows, ["duck"], ["nc", "random"], {"n_trials": 10})
    cell = s["cells"]["duck/nc"]
    assert cell["outcomes"]["fail_perception"]["k"] == 3
    assert cell["outcomes"]["fail_motion_planning"]["k"] == 2
    assert cell[COMBINED_PLANNING]["k"] == 5
    md = table2_markdown(s)
    table = md.split("## Reproduced (simulation)")[1].split("## Paper")[0]
    planning_row = next(line for line in table.splitlines() if line.startswith("| Fail (motion planning) |"))
    assert planning_row.split("|")[2].strip().startswith("5 (50%")
    perception_row = next(line for line in table.splitlines() if line.startswith("| … of which perception |"))
    assert perception_row.split("|")[2].strip().startswith("3 (30%")
    lines = {r[0]: r for r in csv.reader(io.StringIO(table2_csv(s)))}
    assert lines["Fail (perception)"][1] == "3"
    assert lines["Fail (motion planning)"][1] == "2"
    assert lines["Fail (motion planning incl. perception)"][1] == "5"
