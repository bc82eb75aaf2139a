"""net_partition, net_delay, net_loss: the broker in one network namespace,
the workers in another, joined by a veth pair (farmkit.Netns); the test's
clients reach the broker inside the broker's namespace. The link is set
down and up (partition), delayed (tc netem, or a delaying TCP relay where
the kernel has no sch_netem) and made lossy (tc netem, or nftables
dropping packets at random on the workers' veth)."""

import re
import subprocess
import time

from common import populate, requeued, runs
from farmkit import HERE, PY, free_port
from jobstream import FULL, Stream, fault_record, wait_for, write_fragment

HEARTBEAT, LIVENESS = 100, 5
FAULT_S = 5.0 if FULL else 1.5
DELAY_MS = 100
LOSS_PERCENT = 10


def start_net_farm(farms, netns, variants, terrains, relay_delay_ms=None):
    farm = farms(heartbeat=HEARTBEAT, liveness=LIVENESS, netns=netns)
    farm.start_broker()
    relay = None
    if relay_delay_ms is not None:
        port = free_port()
        relay, log = farm.spawn_other(
            [PY, HERE / "relay.py", netns.addr_b, port, netns.addr_b, farm.port, relay_delay_ms],
            "relay", netns.ns_b)
        wait_for(lambda: relay.poll() is not None or "relay ready" in farm.read(log), 20,
                 "the relay to listen")
        assert relay.poll() is None, farm.read(log)
        farm.worker_endpoint = f"tcp://{netns.addr_b}:{port}"
    return populate(farm, terrains), relay


def stream_for(farm, variants):
    return Stream(farm.endpoint, variants, clients=4, jobs_per_client=100000, window=4,
                  attempt_s=10.0, total_s=120.0, ctx=farm.ctx)


def after_fault(farm, stream, requeued0, since):
    """Once the fault is over: 40 more jobs completed, the stream finished
    and its counts clean; (counts, recover_ms from since, jobs requeued)."""
    c = stream.wind_down(40, 60)
    recover, = stream.recovers_ms([since])
    return c, recover, requeued(farm) - requeued0


def farm_note(rate0, during, requeues, c):
    """The part of a scenario's note every net scenario has."""
    return (f"4 workers x 1 thread, heartbeat {HEARTBEAT} ms x {LIVENESS}, clients inside the "
            f"broker's namespace; {rate0:.0f} jobs/s before, {during:.0f} during; requeued "
            f"{requeues}; client retries {c['retries']}")


def latency_ms(job):
    return (job.done_at - job.first_send) * 1000


def pre_fault(stream, seconds=0.5):
    """Let the stream run a while; its rate (jobs/s) and largest latency (ms)."""
    stream.wait_completed(20, 60)
    t = time.monotonic()
    time.sleep(seconds)
    done = [j for j in stream.jobs if j.done_at is not None and j.result is not None]
    return stream.rate(t, time.monotonic()), max(latency_ms(j) for j in done)


def first_slow(stream, t0, threshold_ms):
    """Time (ms after t0) of the first completion slower than threshold, or None."""
    slow = [j.done_at for j in stream.jobs if j.done_at is not None and j.done_at > t0
            and j.result is not None and latency_ms(j) > threshold_ms]
    return (min(slow) - t0) * 1000 if slow else None


def test_net_partition(netns, farms, walk_variants):
    variants, terrains = walk_variants
    farm, _ = start_net_farm(farms, netns, variants, terrains)
    requeued0 = requeued(farm)
    stream = stream_for(farm, variants).start()
    rate0, _ = pre_fault(stream)
    netns.link(False)
    t0 = time.monotonic()
    try:
        _, t_detect = wait_for(lambda: farm.connections() == 0, 20,
                               "the broker to declare the partitioned workers gone")
        time.sleep(max(0.0, t0 + FAULT_S - time.monotonic()))
        during = stream.rate(t_detect, time.monotonic())
    finally:
        netns.link(True)
    t_heal = time.monotonic()
    _, t_back = wait_for(lambda: farm.connections() >= 4, 30, "the workers to reconnect")
    c, recover, requeues = after_fault(farm, stream, requeued0, t_heal)
    assert during == 0.0, "jobs completed while every worker was cut off"
    note = (f"`ip link set {netns.dev_w} down` in the workers' namespace for {FAULT_S:g} s; "
            f"{farm_note(rate0, during, requeues, c)}; workers back "
            f"{(t_back - t_heal) * 1000:.0f} ms after the heal; detect = link down -> status "
            f"lists no worker connection; recover = link up -> last job in flight at the heal "
            f"answered")
    write_fragment("fault", "net_partition",
                   fault_record(stream, (t_detect - t0) * 1000, recover, note,
                                runs(farm, stream, requeues),
                                {"reconnect_ms": round((t_back - t_heal) * 1000, 1)}))


def test_net_delay(netns, farms, walk_variants):
    variants, terrains = walk_variants
    why = netns.netem("delay 1ms")
    if why is None:
        netns.netem_off()
        farm, relay = start_net_farm(farms, netns, variants, terrains)
        mechanism = f"tc netem delay {DELAY_MS}ms on both ends of the veth"
    else:
        farm, relay = start_net_farm(farms, netns, variants, terrains, relay_delay_ms=DELAY_MS)
        mechanism = (f"no tc netem here ({why}): a userspace TCP relay (tests/fault/relay.py) "
                     f"in the broker's namespace, between the workers and the broker, holding "
                     f"each forwarded chunk {DELAY_MS} ms, both ways")
    requeued0 = requeued(farm)
    stream = stream_for(farm, variants).start()
    rate0, max0 = pre_fault(stream)
    if relay is None:
        assert netns.netem(f"delay {DELAY_MS}ms") is None
    else:
        relay.send_signal(10)   # SIGUSR1: delay on
    t0 = time.monotonic()
    try:
        time.sleep(FAULT_S)
        during = stream.rate(t0 + 0.5, time.monotonic())
    finally:
        if relay is None:
            netns.netem_off()
        else:
            relay.send_signal(12)   # SIGUSR2: delay off
    t_off = time.monotonic()
    c, recover, requeues = after_fault(farm, stream, requeued0, t0)
    slow = [j for j in stream.jobs if j.result is not None and t0 < j.first_send
            and j.done_at < t_off]
    # the delay was real: jobs sent during it took at least a round trip of it
    assert slow and min(latency_ms(j) for j in slow) >= 2 * DELAY_MS * 0.9, \
        f"jobs under the delay were not delayed (min {min(latency_ms(j) for j in slow)} ms)"
    assert during > 0, "no job completed under the delay"
    detect = first_slow(stream, t0, max(max0, DELAY_MS))
    assert detect is not None
    note = (f"delay {DELAY_MS} ms each way for {FAULT_S:g} s by {mechanism}; "
            f"{farm_note(rate0, during, requeues, c)}; detect = delay on -> first job answered "
            f"slower than both the pre-fault maximum ({max0:.0f} ms) and the delay; recover = "
            f"delay on -> last job in flight at that moment answered")
    write_fragment("fault", "net_delay", fault_record(stream, detect, recover, note,
                                                      runs(farm, stream, requeues),
                                                      {"mechanism": mechanism}))


def test_net_loss(netns, farms, walk_variants):
    variants, terrains = walk_variants
    farm, _ = start_net_farm(farms, netns, variants, terrains)
    requeued0 = requeued(farm)
    netem_why = netns.netem("loss 1%")
    if netem_why is None:
        netns.netem_off()
    stream = stream_for(farm, variants).start()
    rate0, max0 = pre_fault(stream)
    if netem_why is None:
        assert netns.netem(f"loss {LOSS_PERCENT}%") is None
        mechanism = f"tc netem loss {LOSS_PERCENT}% on both ends of the veth"
    else:
        netns.nft_loss(LOSS_PERCENT)
        mechanism = (f"no tc netem here ({netem_why}): nftables in the workers' namespace "
                     f"dropping {LOSS_PERCENT}% of packets at random (numgen random mod 100) "
                     f"in and out of its veth")
    t0 = time.monotonic()
    requeued_seen = []

    def watch():
        s = farm.status(0.5)
        if s and s["jobs"]["requeued"] > requeued0 and not requeued_seen:
            requeued_seen.append(time.monotonic())
    try:
        end = t0 + FAULT_S
        while time.monotonic() < end:
            watch()
            time.sleep(0.02)
        during = stream.rate(t0, time.monotonic())
        dropped = None
        if netem_why is not None:
            listing = subprocess.run(["ip", "netns", "exec", netns.ns_w, "nft", "list",
                                      "table", "inet", "ffloss"], capture_output=True,
                                     timeout=30).stdout.decode()
            dropped = sum(int(n) for n in re.findall(r"counter packets (\d+)", listing))
    finally:
        if netem_why is None:
            netns.netem_off()
        else:
            netns.nft_off()
    c, recover, requeues = after_fault(farm, stream, requeued0, t0)
    assert during > 0, "no job completed under the loss"
    if dropped is not None:
        assert dropped > 0, "nftables dropped no packet"
    slow = first_slow(stream, t0, max0)
    cands = [x for x in (slow, (requeued_seen[0] - t0) * 1000 if requeued_seen else None)
             if x is not None]
    detect = min(cands) if cands else None
    note = (f"{LOSS_PERCENT}% packet loss for {FAULT_S:g} s by {mechanism}"
            f"{f' ({dropped} packets dropped)' if dropped is not None else ''}; "
            f"{farm_note(rate0, during, requeues, c)}; detect = loss on -> first job answered "
            f"slower than the pre-fault maximum ({max0:.0f} ms) or the first requeue, whichever "
            f"first (null when neither happened); recover = loss on -> last job in flight at "
            f"that moment answered")
    write_fragment("fault", "net_loss", fault_record(stream, detect, recover, note,
                                                     runs(farm, stream, requeues),
                                                     {"mechanism": mechanism}))
