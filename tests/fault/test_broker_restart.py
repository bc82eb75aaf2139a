"""broker_restart: the broker killed with SIGKILL and started again (same
--data, same port) during a batch: the clients retry with the same job ids,
the batch completes, and the terrain store is intact (every stored file's
hash is unchanged and every terrain is still `has`)."""

import hashlib
import time
from datetime import datetime

from common import JOBS, runs, start_farm
from jobstream import (FULL, Stream, call, fault_record, make_terrain, protocol, wait_for,
                       write_fragment)

RESTARTS = 3 if FULL else 1


def store_hashes(farm):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((farm.data / "terrains").iterdir())}


def worker_noticed(farm, after_wall):
    """The wall-clock time of the first "connecting again" line after after_wall."""
    times = []
    for _, path in farm.workers:
        for line in farm.read(path).splitlines():
            if "connecting again" in line:
                stamp = datetime.strptime(line[:23], "%Y-%m-%dT%H:%M:%S.%f")
                t = (stamp - datetime(1970, 1, 1)).total_seconds()
                if t >= after_wall - 0.002:
                    times.append(t)
    return min(times) if times else None


def test_broker_restart(farms, walk_variants):
    variants, terrains = walk_variants
    farm = start_farm(farms, variants, terrains, workers=4)
    ids = sorted({v.terrain_id for v in variants})
    fresh = []
    for k in range(RESTARTS):   # one more terrain uploaded just before each kill
        fresh.append(make_terrain(farm.directory, f"fresh{k}", "hills", 3 + k, 0.1))
    # an open-ended stream, finished JOBS completions after the last restart
    stream = Stream(farm.endpoint, variants, clients=4, jobs_per_client=1000000, window=4,
                    attempt_s=1.0, total_s=120.0).start()
    detects, restarts = [], []
    # Jobs a restart makes run twice: those the dying broker had requeued,
    # and those running on the workers at the kill (their FINALs go to the
    # dead broker; the clients' retries run them again): at most one a
    # worker connection.
    reruns_allowed = 0
    for k in range(RESTARTS):
        stream.wait_completed(stream.completed_count() + JOBS, 60)
        data = fresh[k][0].read_bytes()   # one chunk, on the test's own DEALER (fast)
        reply = call(farm.endpoint, protocol.TERRAIN,
                     protocol.terrain_request("put", fresh[k][1], None, 0, len(data), data),
                     farm.ctx)
        assert reply and reply.get("ok") and reply["complete"] is True, reply
        ids.append(fresh[k][1])
        hashes = store_hashes(farm)
        assert len(hashes) == len(ids)
        before = farm.status()
        reruns_allowed += before["jobs"]["requeued"] + farm.connections(before)
        farm.broker.kill()
        t0, wall0 = time.monotonic(), time.time()
        farm.broker.wait(10)
        t_up = time.monotonic()
        farm.start_broker()
        restart_ms = (time.monotonic() - t_up) * 1000
        restarts.append(t0)

        def noticed():
            w = worker_noticed(farm, wall0)
            retry = next((t for t in stream.retry_times if t >= t0), None)
            cands = [x for x in ((w - wall0) if w else None,
                                 (retry - t0) if retry else None) if x is not None]
            return min(cands) if cands else None
        d, _ = wait_for(noticed, 20, "a worker or a client to notice the broker's death")
        detects.append(d * 1000)
    c = stream.wind_down(JOBS, 60)
    recovers = stream.recovers_ms(restarts)
    assert c["retries"] > 0, "the clients never retried: the broker was not killed mid-batch?"
    # the store: the same files, byte for byte, and every terrain still there
    ids.sort()
    assert store_hashes(farm) == hashes
    for tid in ids:
        reply = call(farm.endpoint, protocol.TERRAIN, protocol.terrain_request("has", tid),
                     farm.ctx)
        assert reply and reply.get("ok") and reply["has"] is True, reply
    s = farm.status()
    assert s["broker"]["store_terrains"] == len(ids)
    reruns_allowed += s["jobs"]["requeued"]
    note = (f"{RESTARTS} broker SIGKILL(s) + restart on the same port and --data mid-batch, "
            f"4 workers, heartbeat {farm.heartbeat} ms x {farm.liveness}, client attempt "
            f"deadline {stream.attempt_s:g} s; last restart answered in {restart_ms:.0f} ms; "
            f"{c['retries']} job resends (lazy pirate, same ids); store: {len(ids)} terrains (one "
            f"uploaded just before each kill), sha256 of every file equal before/after, all "
            f"`has`; detect = kill -> first of "
            f"a worker's 'connecting again' log line or a client's retry; recover = kill -> "
            f"last job in flight at the kill answered")
    write_fragment("fault", "broker_restart",
                   fault_record(stream, max(detects), max(recovers), note,
                                runs(farm, stream, reruns_allowed)))
