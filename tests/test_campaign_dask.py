"""The Dask path: trials as tasks on an in-process LocalCluster, with the
same rows as the local engine and the same isolation of a crashing trial."""
import pytest

pytest.importorskip("distributed", reason="the cluster extra (dask[distributed]) is not installed")

from distributed import Client, LocalCluster  # noqa: E402

from campaign_fakes import fake_trial  # noqa: E402
from ncgrasp.experiments.campaign.rows import execute_trial, row_key  # noqa: E402
from ncgrasp.experiments.campaign.specs import make_specs  # noqa: E402
from ncgrasp.experiments.campaign.executors import DaskExecutor  # noqa: E402
from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                      dashboard_address=None) as c:
        yield c


def test_two_trials_on_local_cluster_match_in_process_rows(cluster):
    specs = make_specs(["duck"], ["nc", "random"], 1, master_seed=6)
    with Client(cluster) as client:
        rows = list(DaskExecutor("campaign_fakes:fake_trial", client, timeout_s=60).run(specs))
    assert sorted(r["trial_id"] for r in rows) == ["duck/nc/0000", "duck/random/0000"]
    assert {row_key(r) for r in rows} == {row_key(execute_trial(fake_trial, s)) for s in specs}


def test_crash_and_exception_in_dask_task_become_error_rows(cluster):
    specs = make_specs(["duck"], ["nc"], 3, master_seed=6)  # index 1 raises, 2 segfaults
    with Client(cluster) as client:
        rows = {r["trial_id"]: r for r in
                DaskExecutor("campaign_fakes:misbehaving_trial", client, timeout_s=30).run(specs)}
    assert rows["duck/nc/0000"]["outcome"] != "error"
    assert rows["duck/nc/0001"]["engine_error"]["kind"] == "exception"
    assert rows["duck/nc/0002"]["engine_error"]["kind"] == "crash"
    assert "SIGSEGV" in rows["duck/nc/0002"]["engine_error"]["message"]


def test_campaign_via_scheduler_address(cluster, tmp_path):
    cfg = CampaignConfig(objects=("duck",), planners=("nc", "random"), n_trials=1, master_seed=6,
                         out=tmp_path, executor="dask", scheduler=cluster.scheduler_address,
                         trial_fn="campaign_fakes:fake_trial", timeout_s=60)
    run = run_campaign(cfg, progress=False)
    assert run.new_rows == 2 and (tmp_path / "table2.md").exists()
