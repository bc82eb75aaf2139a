"""What the fault scenarios share: the scale's sizes and the farm set-up."""

from jobstream import FULL, wait_for

#: jobs per client of a scenario's stream, and kills/stalls, by scale
JOBS = 400 if FULL else 40
KILLS = 5 if FULL else 1


def start_farm(farms, variants, terrains, workers=4, threads=1, worker_args=(), **kwargs):
    farm = farms(**kwargs)
    farm.start_broker()
    for _ in range(workers):
        farm.start_worker(threads, *worker_args)
    farm.wait_for_workers(workers * threads)
    for path in terrains:
        farm.upload(path)
    return farm


def busy_worker(farm, processes):
    """(process, worker id) of one of processes whose connection the broker
    says is running a job now (waits for one)."""
    ids = {farm.worker_id(p): p for p in processes}

    def find():
        s = farm.status()
        for w in (s or {}).get("workers", []):
            if w["worker"] in ids and w["busy"] > 0 and ids[w["worker"]].poll() is None:
                return w["worker"]
        return None
    wid, _ = wait_for(find, 20, "a busy worker", interval=0.005)
    return ids[wid], wid


def gone(farm, wid, requeued_before):
    """True once the broker has noticed: the worker is not listed, or a job
    has been requeued."""
    s = farm.status(0.5)
    if s is None:
        return False
    listed = any(w["worker"] == wid for w in s["workers"])
    return (not listed) or s["jobs"]["requeued"] > requeued_before
