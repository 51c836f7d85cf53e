"""What a wait costs on this host: rcl_wait with nothing ready, and a hop slept or polled.

Two measurements with rclpy alone (no node of the graph), behind two findings of issue 16
(benchmarks/README.md, session 7):

1. a wait set with nothing ready and a zero timeout, against a take from an empty
   subscription (a composed loop's DDS poll was the first, is the second now);
2. a ping-pong of a 9-value Float64MultiArray between two processes (lockstep QoS, raw
   bytes), the echoing side taking with the spin loop's wait set (``sleep``) or polling its
   subscription first (``poll``, what the stepper's ``spin_wait`` does): the round trip is
   two hops of the lockstep chain.

    source .venv/bin/activate && source install/setup.bash
    python benchmarks/bench_wait.py [--round-trips 3000] [--repeat 2]

Run it with nothing else on the machine, once as is and once with a PM QoS request held
(``--cpu-latency 0``: the script holds 0 us on /dev/cpu_dma_latency, root only): the poll
pays only while idle cores halt.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

_POLL_S = 0.002   # the poller's budget per message before it sleeps


def _node(name: str):
    import rclpy

    rclpy.init()
    return rclpy.create_node(name)


def wait_costs(n: int = 3000) -> dict[str, float]:
    """Microseconds per call: a zero-timeout wait on 3 empty subscriptions (wall, CPU), a
    take from each of them."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from std_msgs.msg import Float64MultiArray

    node = _node('bench_wait')
    subs = [node.create_subscription(Float64MultiArray, f'/bench_wait_{i}', lambda m: None,
                                     10, raw=True) for i in range(3)]
    ws = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, node.context.handle)
    t, c = time.perf_counter(), time.process_time()
    for _ in range(n):
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        ws.wait(0)
        ws.get_ready_entities('subscription')
    wall, cpu = (time.perf_counter() - t) / n * 1e6, (time.process_time() - c) / n * 1e6
    t = time.perf_counter()
    for _ in range(n):
        for s in subs:
            s.handle.take_message(Float64MultiArray, True)
    take = (time.perf_counter() - t) / n / len(subs) * 1e6
    node.destroy_node()
    return {'wait0_wall_us': wall, 'wait0_cpu_us': cpu, 'take_empty_us': take}


def _ping_pong(role: str, how: str, n: int) -> None:
    """One side of the ping-pong (a subprocess); 'a' prints its figures as one line."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    from pwa_runtime.topics import lockstep_qos

    node = _node(f'bench_pp_{role}')
    out, inp = ('/bench_ping', '/bench_pong') if role == 'a' else ('/bench_pong', '/bench_ping')
    pub = node.create_publisher(Float64MultiArray, out, lockstep_qos())
    sub = node.create_subscription(Float64MultiArray, inp, lambda m: None, lockstep_qos(),
                                   raw=True)
    ws = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
    h = sub.handle
    msg = serialize_message(Float64MultiArray(data=[0.0] * 9))

    def take():
        if how == 'poll':
            t_end = time.perf_counter() + _POLL_S
            while time.perf_counter() < t_end:
                got = h.take_message(Float64MultiArray, True)
                if got is not None:
                    return got
        while True:
            got = h.take_message(Float64MultiArray, True)
            if got is not None:
                return got
            ws.clear_entities()
            ws.add_subscription(h)
            ws.wait(1_000_000_000)

    t_end = time.monotonic() + 30
    while (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0) \
            and time.monotonic() < t_end:
        time.sleep(0.05)
    time.sleep(0.5)
    if role == 'a':
        rts = []
        c = time.process_time()
        for _ in range(n):
            t = time.perf_counter()
            pub.publish(msg)
            take()
            rts.append(time.perf_counter() - t)
        cpu = (time.process_time() - c) / n * 1e6
        rts = sorted(rts[n // 20:])
        print(f'{statistics.median(rts) * 1e6:.1f} {rts[int(len(rts) * 0.9)] * 1e6:.1f} '
              f'{cpu:.1f}', flush=True)
    else:
        for _ in range(n):
            take()
            pub.publish(msg)
        time.sleep(0.3)
    node.destroy_node()


def ping_pong(how: str, n: int) -> tuple[float, float, float]:
    """(median, 90th percentile round trip, CPU of the pinging side per round trip), us."""
    cmd = [sys.executable, __file__, '--side']
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '97'))
    b = subprocess.Popen([*cmd, 'b', how, str(n)], env=env)
    try:
        a = subprocess.run([*cmd, 'a', how, str(n)], env=env, capture_output=True, text=True,
                           timeout=300, check=True)
    finally:
        b.wait(60)
    med, p90, cpu = (float(v) for v in a.stdout.split())
    return med, p90, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--round-trips', type=int, default=3000)
    ap.add_argument('--repeat', type=int, default=2, help='ping-pong rounds per way, '
                    'interleaved')
    ap.add_argument('--cpu-latency', default='none', metavar='none|US',
                    help='hold a PM QoS request of US microseconds meanwhile (root)')
    ap.add_argument('--side', nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.side:
        _ping_pong(a.side[0], a.side[1], int(a.side[2]))
        return 0
    from contextlib import nullcontext

    from pwa_runtime.cpu_latency import CpuLatencyRequest

    hold = nullcontext() if a.cpu_latency == 'none' else CpuLatencyRequest(int(a.cpu_latency))
    with hold:
        print(f'load average {os.getloadavg()[0]:.2f}; PM QoS request: {a.cpu_latency}',
              flush=True)
        w = subprocess.run([sys.executable, '-c', 'import json, bench_wait; '
                            'print(json.dumps(bench_wait.wait_costs()))'],
                           cwd=os.path.dirname(os.path.abspath(__file__)), check=True,
                           capture_output=True, text=True, env=dict(
                               os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'))
        import json

        c = json.loads(w.stdout)
        print(f'wait set, nothing ready, zero timeout: {c["wait0_wall_us"]:.1f} us wall, '
              f'{c["wait0_cpu_us"]:.1f} us CPU; take from an empty subscription: '
              f'{c["take_empty_us"]:.2f} us', flush=True)
        for r in range(a.repeat):
            for how in ('sleep', 'poll'):
                med, p90, cpu = ping_pong(how, a.round_trips)
                print(f'ping-pong ({how}, round {r + 1}): round trip median {med:.0f} us, '
                      f'90th percentile {p90:.0f} us, CPU of the pinging side {cpu:.0f} us',
                      flush=True)
        print(f'load average {os.getloadavg()[0]:.2f}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
