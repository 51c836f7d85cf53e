"""Intra-process delivery in a composed run (pwa_runtime.intra), against a real process
outside it.

E.4.1 ``--composed`` (intra-process delivery on, the default) while an outsider process
listens to /measurement and /command, as ``ros2 bag record`` would, and sends the run's
recorder two record batches that do not decode:

* the outsider hears every step of both topics once, in order, though inside the
  process they never touch DDS: the messages go out to it, the controller's command
  publisher (created at step 0, before the outsider is matched to it) included;
* the loop's own readers drop the DDS copies of what they already got: the bag holds
  every step once, and nobody counted a stale or duplicate message;
* what comes from outside still reaches the loop: the recorder counts the two batches
  as unreadable, the run is complete.

Needs the workspace built and sourced (``scripts/ws.sh test`` does both).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time

from pwa_bringup.bagio import bag_counts, bag_metadata, read_arrays
from pwa_bringup.launcher import find_executable, run_dir_of

STEPS = 1000          # 0.5 s at dt = 0.5 ms

OUTSIDER = r'''
import json, struct, sys, time
import rclpy
from std_msgs.msg import Float64MultiArray, UInt8MultiArray
from pwa_runtime.batching import BATCH_DEPTH, BATCH_TOPIC
from pwa_runtime.topics import RUN_STATUS, RunState, cdr_layout, decode_cdr, lockstep_qos

steps = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node('outsider')
heard = {'measurement': [], 'command': []}
done = []

def on(topic):
    def cb(raw):
        _labels, _count, pos = cdr_layout(raw)
        heard[topic].append(int(struct.unpack_from('<d', raw, pos)[0]))
    return cb

def on_status(raw):
    d = decode_cdr(RUN_STATUS, raw, allow_nonfinite=True)
    if int(d[RUN_STATUS.index('state')]) in (int(RunState.DONE), int(RunState.ABORTED)):
        done.append(time.monotonic())

subs = [node.create_subscription(Float64MultiArray, t, on(t), lockstep_qos(), raw=True)
        for t in heard]
subs.append(node.create_subscription(Float64MultiArray, RUN_STATUS.name, on_status,
                                     lockstep_qos(), raw=True))
garbage = node.create_publisher(UInt8MultiArray, BATCH_TOPIC, lockstep_qos(BATCH_DEPTH))
print('ready', flush=True)
sent = False
t_end = time.monotonic() + 120
while time.monotonic() < t_end:
    rclpy.spin_once(node, timeout_sec=0.05)
    if not sent and len(heard['measurement']) >= 20:
        for _ in range(2):
            garbage.publish(b'\x00\x01\x00\x00' + b'\xff' * 40)
        sent = True
    if done and (len(heard['command']) >= steps or time.monotonic() > done[0] + 5):
        break
print(json.dumps({'heard': heard, 'sent': sent, 'done': bool(done)}), flush=True)
'''


def test_a_composed_run_serves_a_reader_outside_and_hears_a_sender_outside(tmp_path):
    bag = tmp_path / 'bag'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    # the stepper starts once a 4th subscriber (the outsider) is matched to measurement
    log_path = tmp_path / 'scenario.log'
    outsider = None
    with log_path.open('w') as log_file:
        run = subprocess.Popen(
            [find_executable('pwa_bringup', 'scenario'), 'e41', '--composed', '--bag', str(bag),
             '--t-end', str(STEPS * 5e-4), '--seed', '5', '--cpu-latency', 'none',
             '--set', 'hydraulic_plant.min_subscribers=4'],
            stdout=log_file, stderr=subprocess.STDOUT, env=env)
    try:
        m = None
        t_end = time.monotonic() + 60   # the launcher names its (locked) domain first
        while m is None and time.monotonic() < t_end and run.poll() is None:
            m = re.search(r'ROS_DOMAIN_ID=(\d+)', log_path.read_text())
            time.sleep(0.05)
        assert m, log_path.read_text()[-3000:]
        outsider = subprocess.Popen([sys.executable, '-c', OUTSIDER, str(STEPS)],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=dict(env, ROS_DOMAIN_ID=m.group(1)))
        out, err = outsider.communicate(timeout=150)
        code = run.wait(timeout=60)
    finally:
        for p in (run, outsider):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(10)
    assert code == 0, log_path.read_text()[-3000:]
    assert outsider.returncode == 0, err[-3000:]
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen['sent'] and seen['done'], seen
    # outside: every step of both topics once, in order
    assert seen['heard']['measurement'] == list(range(STEPS))
    assert seen['heard']['command'] == list(range(STEPS))
    report = json.loads((run_dir_of(bag) / 'run.json').read_text())
    assert report['intra_process'] is True and report['complete'], report['reason']
    assert report['faults'] == 0 and report['steps'] == STEPS
    ip = report['spin']['intra_process']
    # inside: measurement to 2 readers, setpoint to 1, command to 1, batches to 1; DDS
    # wrote measurement and command (the outsider listens to those only), and the loop's
    # readers dropped the copies it had (2 of each measurement, 1 of each command) but
    # the last few, still in flight when the loop ended
    assert ip['local_messages'] >= 4 * STEPS, ip
    assert ip['dds_copies_sent'] == 2 * STEPS, ip
    assert 3 * STEPS - 20 <= ip['dds_copies_dropped'] <= 3 * STEPS, ip
    counts = bag_counts(bag)
    for topic in ('/measurement', '/setpoint', '/command', '/clock'):
        assert counts[topic] == STEPS, (topic, counts)
    a = read_arrays(bag, ['/command'])['/command']
    assert list(a['k']) == list(range(STEPS))
    # from outside, through DDS, into the loop's recorder
    c = bag_metadata(bag)['custom_data']
    assert c['pwa.batch_unreadable'] == '2' and c['pwa.complete'] == 'true', c


def test_intra_process_off_sends_everything_through_dds(tmp_path):
    """``--intra-process off``: the composed loop as before (every message a DDS write),
    recorded in run.json; the bag is complete."""
    bag = tmp_path / 'bag'
    p = subprocess.run([find_executable('pwa_bringup', 'scenario'), 'e41', '--composed', '--bag',
                        str(bag), '--t-end', '0.05', '--intra-process', 'off',
                        '--cpu-latency', 'none'],
                       capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'))
    assert p.returncode == 0, p.stderr[-3000:]
    report = json.loads((run_dir_of(bag) / 'run.json').read_text())
    assert report['intra_process'] is False and report['complete'], report['reason']
    assert report['spin']['intra_process'] is None
    assert report['steps'] == 100 and report['messages']['/command'] == 100
