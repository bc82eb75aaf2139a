"""worker_sigstop: a busy worker stopped (SIGSTOP) for longer than its
liveness, then resumed (SIGCONT): its job is requeued and answered by
another worker, its late reply is dropped, and it rejoins and takes jobs.

The stream runs long walks (tens of ms each) so a busy worker is nearly
always inside one when it is stopped. When it was not (the REQUEST was
still in its socket's queue: the job is requeued and no late reply ever
exists), the stop is repeated, at most 3 times in all."""

import signal
import time

from common import busy_worker, gone, runs, start_farm
from jobstream import FULL, Stream, fault_record, wait_for, write_fragment

STALL_S = 3.0 if FULL else 1.0
DROP_BROKER = "its FINAL is dropped"
DROP_WORKER = "a result for a connection since replaced: dropped"


def test_worker_sigstop(farms, heavy_variants):
    variants, terrains = heavy_variants
    farm = start_farm(farms, variants, terrains, workers=4)   # --verbose: the drop is logged
    logs = dict(farm.workers)
    requeued0 = farm.status()["jobs"]["requeued"]
    stream = Stream(farm.endpoint, variants, clients=4, jobs_per_client=100000, window=2,
                    attempt_s=8.0, total_s=150.0).start()
    stream.wait_completed(8, 60)
    assert STALL_S * 1000 > 3 * farm.heartbeat * farm.liveness   # well past the liveness
    cycles = []
    try:
        for attempt in range(3):
            process, wid = busy_worker(farm, farm.alive_workers())
            log = logs[process]
            before = farm.status()["jobs"]["requeued"]
            drops_before = (farm.read(farm.broker_log).count(DROP_BROKER),
                            farm.read(log).count(DROP_WORKER))
            process.send_signal(signal.SIGSTOP)
            t0 = time.monotonic()
            try:
                _, t_detect = wait_for(lambda: gone(farm, wid, before), 10,
                                       f"the broker to notice worker {wid} stopped")
                time.sleep(max(0.0, t0 + STALL_S - time.monotonic()))
                s = farm.status()
                assert not any(w["worker"] == wid for w in s["workers"]), \
                    "a worker stopped past its liveness is still listed"
            finally:
                process.send_signal(signal.SIGCONT)
            t_cont = time.monotonic()

            def rejoined():
                s = farm.status()
                return next((w for w in (s or {}).get("workers", []) if w["worker"] == wid),
                            None)
            entry, t_listed = wait_for(rejoined, 20, f"worker {wid} to rejoin")
            done0 = entry["jobs_done"]
            wait_for(lambda: (rejoined() or {}).get("jobs_done", 0) > done0, 20,
                     f"worker {wid} to take jobs again")
            assert process.poll() is None
            broker_drop = farm.read(farm.broker_log).count(DROP_BROKER) > drops_before[0]
            worker_drop = farm.read(log).count(DROP_WORKER) > drops_before[1]
            cycles.append({"t0": t0, "detect_ms": (t_detect - t0) * 1000,
                           "rejoin_ms": (t_listed - t_cont) * 1000,
                           "dropped_by": "broker" if broker_drop else
                           "worker" if worker_drop else None})
            if broker_drop or worker_drop:
                break
    finally:
        stream.finish()
    c = stream.wind_down()
    recovers = stream.recovers_ms([cy["t0"] for cy in cycles])
    s = farm.status()
    requeued = s["jobs"]["requeued"] - requeued0
    assert requeued >= len(cycles), s["jobs"]   # each stop caught a job: it went elsewhere
    # the late reply went nowhere: the broker dropped it, or the worker did
    last = cycles[-1]
    assert last["dropped_by"], f"in {len(cycles)} stops, no late reply was seen dropped"
    where = {"broker": "the broker (log: worker unknown (late, or declared dead): its FINAL "
                       "is dropped)",
             "worker": "the worker itself (its connection had been replaced)"}
    note = (f"SIGSTOP {STALL_S:g} s of a busy worker (liveness {farm.heartbeat} ms x "
            f"{farm.liveness}), then SIGCONT; {len(cycles)} stop(s) to catch one inside a walk; "
            f"requeued {requeued}; the late reply dropped by {where[last['dropped_by']]}; "
            f"rejoined {last['rejoin_ms']:.0f} ms after SIGCONT and took jobs; client retries "
            f"{c['retries']}; detect = SIGSTOP -> status shows the worker gone or "
            f"jobs.requeued up; recover = SIGSTOP -> last job in flight at the stop answered")
    write_fragment("fault", "worker_sigstop",
                   fault_record(stream, last["detect_ms"], recovers[-1], note,
                                runs(farm, stream, requeued),
                                {"rejoin_ms": round(last["rejoin_ms"], 1),
                                 "stops": len(cycles)}))
