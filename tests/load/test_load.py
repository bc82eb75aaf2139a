"""The load test: 32 concurrent clients (a thread each, each with its own
DEALER and client name, at most 4 jobs in flight) x 1,000 walk jobs (50 at
the short scale) over 4 workers of 1 thread, on loopback; once clean, once
with a busy worker killed with SIGKILL every few seconds (a replacement
started each time). 0 lost, 0 duplicated, every result equal to the
in-process one; p50 and p99 latency and throughput reported."""

import os
import time

from common import busy_worker, requeued, runs, start_farm
from jobstream import FULL, Stream, write_fragment

CLIENTS = 32
JOBS = 1000 if FULL else 50
WINDOW = 4
KILL_EVERY_S = 2.0


def run(farm, variants, scenario, kill):
    total = CLIENTS * JOBS
    requeued0 = requeued(farm)
    cpu0 = os.times()
    stream = Stream(farm.endpoint, variants, clients=CLIENTS, jobs_per_client=JOBS,
                    window=WINDOW, attempt_s=15.0, total_s=900.0 if FULL else 120.0,
                    threads=CLIENTS).start()
    kills = 0
    if kill:
        # short: one kill a third of the way; full: one every KILL_EVERY_S seconds
        stream.wait_completed(total // 3, 120)
        next_kill = time.monotonic()
        while stream.completed_count() < total * 0.9 and kills < (1000 if FULL else 1):
            if time.monotonic() >= next_kill:
                victim, _ = busy_worker(farm, farm.alive_workers())
                victim.kill()
                victim.wait(10)
                farm.start_worker(1)
                kills += 1
                next_kill = time.monotonic() + KILL_EVERY_S
            time.sleep(0.05)
    stream.join()
    cpu1 = os.times()
    c = stream.assert_clean(total)
    wall = stream.ended - stream.started
    client_cpu = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)
    requeues = requeued(farm) - requeued0
    if kill:
        assert kills >= 1 and requeues >= 1, (kills, requeues)
    else:
        # Nothing failed, so nothing may have been requeued or run twice: a
        # worker that died on its own (a sanitizer abort) shows here first.
        assert requeues == 0, f"{requeues} job(s) requeued in a run without faults"
    executed = runs(farm, stream, requeues)
    if not kill:
        assert executed["executions"] == total, executed
    record = {"clients": CLIENTS, "jobs": total, "completed": c["completed"], "lost": c["lost"],
              "duplicates": c["duplicates"], "mismatched": c["mismatched"], **executed,
              "p50_ms": c["p50_ms"], "p99_ms": c["p99_ms"],
              "jobs_per_s": round(stream.jobs_per_s(), 1),
              "kills": kills, "requeued": requeues, "retries": c["retries"],
              "wall_s": round(wall, 2), "client_cpu_s": round(client_cpu, 2),
              "note": (f"{CLIENTS} clients (a thread each, own DEALER and client name, window "
                       f"{WINDOW}) x {JOBS} walks over 4 workers x 1 thread on loopback, "
                       f"{os.cpu_count()} cores shared by the clients (used "
                       f"{client_cpu:.1f} s of CPU in {wall:.1f} s), the broker and the "
                       f"workers; {kills} SIGKILL(s) of a busy worker, {requeues} requeued, "
                       f"{c['retries']} client resends")}
    write_fragment("load", scenario, record)
    return record


def test_load_clean(farms, walk_variants):
    variants, terrains = walk_variants
    run(start_farm(farms, variants, terrains), variants, "clean", kill=False)


def test_load_worker_kills(farms, walk_variants):
    variants, terrains = walk_variants
    run(start_farm(farms, variants, terrains), variants, "worker_kills", kill=True)
