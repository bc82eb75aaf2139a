"""What the fault scenarios and the load test share: the fixtures (both
conftests import them from here), the scale's sizes and the farm set-up."""

import pytest

from farmkit import Farm
from jobstream import FULL, executions, make_variants, stop_streams, wait_for

#: jobs per client of a scenario's stream, and kills/stalls, by scale
JOBS = 400 if FULL else 40
KILLS = 5 if FULL else 1


@pytest.fixture(scope="session")
def walk_variants(tmp_path_factory):
    """(variants, terrain files): 12 cheap walks and their in-process bytes."""
    return make_variants(tmp_path_factory.mktemp("variants"))


@pytest.fixture(scope="session")
def heavy_variants(tmp_path_factory):
    """As walk_variants, long walks (1,500 and 3,000 steps)."""
    return make_variants(tmp_path_factory.mktemp("heavy"), heavy=True)


@pytest.fixture
def farms(tmp_path):
    """make(**kwargs) -> a Farm in its own directory; every stream stopped
    and every farm stopped at teardown, also when the test failed."""
    made = []

    def make(**kwargs):
        farm = Farm(tmp_path / f"farm{len(made)}", **kwargs)
        made.append(farm)
        return farm
    yield make
    stop_streams()
    for farm in made:
        farm.stop()


def start_farm(farms, variants, terrains, workers=4, threads=1, worker_args=(), **kwargs):
    """A new farm (Farm's kwargs) with its broker, `workers` workers of
    `threads` each registered, and the terrains uploaded."""
    farm = farms(**kwargs)
    farm.start_broker()
    return populate(farm, terrains, workers, threads, worker_args)


def populate(farm, terrains, workers=4, threads=1, worker_args=()):
    """Start the workers of a farm whose broker runs, wait for them to
    register, upload the terrains."""
    for _ in range(workers):
        farm.start_worker(threads, *worker_args)
    farm.wait_for_workers(workers * threads)
    for path in terrains:
        farm.upload(path)
    return farm


def runs(farm, stream, reruns_allowed):
    """The stream's jobs as the farm's workers ran them (jobstream.executions):
    reruns_allowed is what the faults explain, the broker's requeues first."""
    return executions(stream, farm.worker_logs(), reruns_allowed)


def requeued(farm):
    """The broker's jobs.requeued now."""
    return farm.status()["jobs"]["requeued"]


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
