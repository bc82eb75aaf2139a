"""worker_sigkill: a worker killed with SIGKILL mid-job, again and again (a
replacement started each time); its jobs complete on the other workers."""

import time

from common import JOBS, KILLS, busy_worker, gone, runs, start_farm
from jobstream import Stream, fault_record, wait_for, write_fragment


def test_worker_sigkill(farms, walk_variants):
    variants, terrains = walk_variants
    farm = start_farm(farms, variants, terrains, workers=4)
    requeued0 = farm.status()["jobs"]["requeued"]
    # an open-ended stream, finished once the last kill is JOBS completions behind
    stream = Stream(farm.endpoint, variants, clients=4, jobs_per_client=1000000, window=4,
                    attempt_s=5.0, total_s=240.0).start()
    detects, kills = [], []
    for k in range(KILLS):
        stream.wait_completed(stream.completed_count() + JOBS, 120)
        process, wid = busy_worker(farm, farm.alive_workers())
        before = farm.status()["jobs"]["requeued"]
        process.kill()
        t0 = time.monotonic()
        _, t_detect = wait_for(lambda: gone(farm, wid, before), 10,
                               f"the broker to notice worker {wid} killed")
        detects.append((t_detect - t0) * 1000)
        kills.append(t0)
        process.wait(10)
        farm.start_worker(1)
    c = stream.wind_down(JOBS, 120)
    recovers = stream.recovers_ms(kills)
    s = farm.status()
    requeued = s["jobs"]["requeued"] - requeued0
    # every kill caught a worker mid-job: its job was requeued, not lost
    assert requeued >= KILLS, s["jobs"]
    farm.wait_for_workers(4)
    note = (f"{KILLS} SIGKILL(s) of a busy worker (1 thread), 4 workers, heartbeat "
            f"{farm.heartbeat} ms x {farm.liveness}; broker requeued {requeued} job(s); "
            f"client retries {c['retries']}; detect = kill -> status shows the worker gone or "
            f"jobs.requeued up (max of {KILLS}: {[round(d) for d in detects]}); recover = kill "
            f"-> last job in flight at the kill answered (max: {[round(r) for r in recovers]})")
    write_fragment("fault", "worker_sigkill", fault_record(stream, max(detects), max(recovers),
                                                           note, runs(farm, stream, requeued)))
