"""A TCP relay that delays what it forwards: the net_delay scenario's
fallback where the kernel has no sch_netem (tests/fault/README.md).

    relay.py LISTEN_HOST LISTEN_PORT TARGET_HOST TARGET_PORT DELAY_MS

Every connection accepted on LISTEN is forwarded to TARGET, both ways. Each
chunk read (at most 64 KiB) is written on DELAY_MS after it was read while
the delay is on, at once while it is off: SIGUSR1 turns the delay on,
SIGUSR2 off (it starts off). Buffers are bounded: 64 chunks a direction (a
reader waits when its writer is that far behind), 64 connections at once.
Prints "relay ready" once listening; runs until SIGTERM (exit 0).
"""

import queue
import signal
import socket
import sys
import threading
import time

CHUNK = 64 * 1024
DEPTH = 64
MAX_CONNECTIONS = 64

delay_s = [0.0]
slots = threading.BoundedSemaphore(MAX_CONNECTIONS)


def pump(src, dst, done):
    """src -> dst through a bounded queue, each chunk held until its time."""
    q = queue.Queue(maxsize=DEPTH)

    def writer():
        try:
            while True:
                item = q.get()
                if item is None:
                    break
                due, data = item
                wait = due - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                dst.sendall(data)
        except OSError:
            pass
        finally:
            try:
                dst.shutdown(socket.SHUT_WR)
            except OSError:
                pass
            done.release()
    t = threading.Thread(target=writer, daemon=True)
    t.start()
    try:
        while True:
            data = src.recv(CHUNK)
            if not data:
                break
            q.put((time.monotonic() + delay_s[0], data))
    except OSError:
        pass
    finally:
        q.put(None)


def serve(conn, target):
    try:
        up = socket.create_connection(target, timeout=10)
        up.settimeout(None)
    except OSError:
        conn.close()
        slots.release()
        return
    for s in (conn, up):
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    done = threading.Semaphore(0)
    threading.Thread(target=pump, args=(conn, up, done), daemon=True).start()
    threading.Thread(target=pump, args=(up, conn, done), daemon=True).start()

    def closer():
        done.acquire()   # one direction ended: end both
        for s in (conn, up):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        done.acquire()
        conn.close()
        up.close()
        slots.release()
    threading.Thread(target=closer, daemon=True).start()


def main(argv):
    if len(argv) != 6:
        sys.exit("usage: relay.py LISTEN_HOST LISTEN_PORT TARGET_HOST TARGET_PORT DELAY_MS")
    listen = (argv[1], int(argv[2]))
    target = (argv[3], int(argv[4]))
    delay = int(argv[5]) / 1000.0
    signal.signal(signal.SIGUSR1, lambda *_: delay_s.__setitem__(0, delay))
    signal.signal(signal.SIGUSR2, lambda *_: delay_s.__setitem__(0, 0.0))
    # the suites stop every process with SIGTERM and expect exit 0 (processes.py)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(listen)
    server.listen(16)
    print("relay ready", flush=True)
    while True:
        conn, _ = server.accept()
        if not slots.acquire(blocking=False):
            conn.close()
            continue
        threading.Thread(target=serve, args=(conn, target), daemon=True).start()


if __name__ == "__main__":
    main(sys.argv)
