"""intercept.dask.compare over a 2-worker LocalCluster (loopback only) returns exactly
the single-process compare's table."""

import pytest

import intercept

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_a_campaign_on_two_workers_is_the_single_process_table(client):
    args = dict(scenarios="throw,A", estimators=["ekf-drag", "paper-queue"], trials=3, seed=5)
    single = intercept.compare(**args, jobs=1)
    done = []
    merged = intercept.dask.compare(client, **args, jobs=1, shards=3,
                                    on_shard_done=lambda d, n: done.append((d, n)))
    assert merged == single
    assert done == [(1, 3), (2, 3), (3, 3)]
    assert len(merged["rows"]) == 2 * 3  # 2 scenarios x (2 estimators + baseline)


def test_bad_arguments_fail_before_any_task(client):
    with pytest.raises(ValueError, match="shard"):
        intercept.dask.compare(client, "throw", "ekf-drag", shard=(1, 2))
    with pytest.raises(ValueError, match="--trials"):
        intercept.dask.compare(client, "throw", "ekf-drag", trials=0)
