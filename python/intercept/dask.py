"""Campaigns on Dask's distributed scheduler (Debian's python3-distributed).

    from distributed import Client
    client = Client("tcp://scheduler:8786")      # or a LocalCluster, or dask-jobqueue
    table = intercept.dask.compare(client, "throw,A", "ekf-drag,smoother", trials=200)

compare(client, ...) takes intercept.compare's arguments after the client, splits
the campaign into shards (`compare --shard I/N`), runs one shard per task on the
client's workers (each with `intercept` importable: the same build or install on
every machine), and merges the shards' campaign files as `intercept merge` does.
The trials of a campaign and their seeds depend only on the arguments, never on
the shard count, so the table equals the single-process compare's, whatever the
number of workers. Paths given (flights, prior) are opened by the workers: they
must be readable there (a shared file system); folders are read in sorted order.
"""


def compare(client, scenarios, estimators, planners=None, trials=20, seed=1, shard=(0, 1), *,
            world="real", mode="measurement", flights=None, up="z", time_scale=1.0, prior=None,
            jobs=0, baseline=True, shards=None, on_shard_done=None):
    """The table intercept.compare returns, computed on `client`'s workers.

    shards: how many shards (default: twice the workers the client has when
    called, at least 1). shard=(i, n) restricts the campaign to its shard i of n
    first (a job array of clusters), then splits that further. jobs: threads per
    shard task (0: all cores of the worker). on_shard_done(done, total), if given,
    is called on the client as shards finish (progress)."""
    from distributed import as_completed

    import intercept

    try:
        outer_index, outer_count = (int(x) for x in shard)
    except (TypeError, ValueError):
        raise ValueError(f"shard: expected (index, count), got {shard!r}") from None
    if outer_count != 1 or outer_index != 0:
        raise ValueError("intercept.dask.compare: shard must be (0, 1); for a job array use "
                         "intercept.compare(..., shard=(i, n)) per job and `intercept merge`")
    if shards is None:
        workers = len(client.scheduler_info().get("workers", {}))
        shards = max(1, 2 * workers)
    shards = int(shards)
    if shards < 1:
        raise ValueError(f"shards: must be >= 1, got {shards}")
    # The arguments are checked here (the same messages as compare) before any task runs.
    args_of = [intercept._compare_args(scenarios, estimators, planners, trials, seed,
                                       (i, shards), world, mode, flights, up, time_scale, prior,
                                       jobs, baseline)
               for i in range(shards)]
    # pure=False: a shard is not cached between calls (wall-clock state aside, the
    # result would be the same, but a rerun after a code change must run again).
    futures = [client.submit(intercept._compare_shard, args, key=f"intercept-shard-{i}-of-"
                             f"{shards}-{id(args_of)}", pure=False)
               for i, args in enumerate(args_of)]
    texts = [None] * shards
    index_of = {f.key: i for i, f in enumerate(futures)}
    done = 0
    for future in as_completed(futures):
        texts[index_of[future.key]] = future.result()  # re-raises a worker's ValueError
        done += 1
        if on_shard_done is not None:
            on_shard_done(done, shards)
    return intercept._merge(texts)
