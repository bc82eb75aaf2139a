"""cache_too_small: a worker whose --cache-mb is below the grid a terrain
needs answers its walks with a clear too_large error naming the cache (not a
crash, not a thrash: the grid is never built or evicted again and again),
and stays up, serving walks on a small terrain afterwards."""

import time

from common import runs
from jobstream import RUN_LINE, Stream, call, make_terrain, protocol, write_fragment

CACHE_MB = 1


def test_cache_too_small(farms, walk_variants, tmp_path):
    variants, terrains = walk_variants
    # 160,000 samples: a grid of about 31 bytes a sample, 5 MB, over a 1 MB cache
    big, big_id = make_terrain(tmp_path, "big", "hills", 20, 0.05)
    farm = farms()
    farm.start_broker()
    worker = farm.start_worker(1, "--cache-mb", CACHE_MB)
    farm.wait_for_workers(1)
    for path in terrains + [big]:
        farm.upload(path)
    wid = farm.worker_id(worker)
    rig = variants[0].rig_json
    replies, times, big_jobs = [], [], []
    for k in range(3):   # the first and two retries under new ids: each refused, quickly
        big_jobs.append(f"big{k}.{time.monotonic_ns()}")
        body = protocol.walk_request(big_jobs[-1], "cachetest", big_id, rig, "json",
                                     {"steps": 4})
        t = time.monotonic()
        reply = call(farm.endpoint, protocol.WALK, body, farm.ctx, timeout=30)
        times.append((time.monotonic() - t) * 1000)
        assert reply is not None, "no answer to a walk on a terrain too big for the cache"
        replies.append(reply)
    t_error = time.monotonic()
    for reply in replies:
        assert reply["ok"] is False, reply
        code, message = protocol.failure(reply["error"])
        assert code == "too_large", reply
        assert "cache" in message and big_id[:8] in message, message
    assert worker.poll() is None, farm.read(dict(farm.workers)[worker])
    log = farm.read(dict(farm.workers)[worker])
    assert f"terrain {big_id} not loaded: too_large" in log, log
    # no thrash: the big grid was never built, nothing was evicted for it
    assert f"terrain {big_id}: " not in log.replace(f"terrain {big_id} not loaded", "")
    assert "evicted" not in log
    s = farm.status()
    entry = next(w for w in s["workers"] if w["worker"] == wid)
    assert entry["cache_limit"] == CACHE_MB << 20 and entry["cache_bytes"] <= entry["cache_limit"]
    # it still serves small terrains
    stream = Stream(farm.endpoint, variants, clients=2, jobs_per_client=20, window=2,
                    attempt_s=5.0, total_s=60.0, ctx=farm.ctx).run()
    c = stream.assert_clean(40)
    stream_runs = runs(farm, stream, 0)   # one worker, no fault: each job run once
    big_runs = [m.group(1) for m in RUN_LINE.finditer(log)]
    assert big_runs == big_jobs, (big_runs, big_jobs)   # each refused walk reached it once
    recover = (min(stream.completions) - t_error) * 1000
    assert worker.poll() is None
    message = protocol.failure(replies[0]["error"])[1]
    note = (f"a 160,000-sample terrain (grid ~5 MB) on a worker with --cache-mb {CACHE_MB}: "
            f"3 walks each answered too_large ('{message[:120]}') in "
            f"{', '.join(f'{t:.0f}' for t in times)} ms, never built nor evicted, the worker "
            f"stayed up; then {c['completed']} small walks on it, all equal to in-process; "
            f"sent/completed count the 3 refused walks as answered as expected; detect = the "
            f"first big walk sent -> its too_large reply; recover = the last refusal -> the "
            f"first small walk answered")
    record = {"sent": c["sent"] + 3, "completed": c["completed"] + 3, "lost": c["lost"],
              "duplicates": c["duplicates"], "mismatched": c["mismatched"],
              "executions": stream_runs["executions"] + len(big_runs), "reruns_allowed": 0,
              "unexecuted": stream_runs["unexecuted"],
              "detect_ms": round(times[0], 1), "recover_ms": round(recover, 1), "note": note}
    write_fragment("fault", "cache_too_small", record)
