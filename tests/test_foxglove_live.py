"""``leo sim --foxglove PORT``: a headless run watched over Foxglove's WebSocket protocol by a
plain client (websocket-client), and the option's bad input."""

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import websocket
from rclpy.serialization import deserialize_message

from leo_bringup.bag import message_definition
from leo_bringup.foxglove_bridge import FoxgloveBridge
from leo_bringup.recorder import message_class

ROOT = Path(__file__).resolve().parents[1]
LEO = [sys.executable, '-m', 'leo_bringup.cli']


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _watch(port, proc, deadline):
    """Connect to the Foxglove server on ``port`` (while ``proc`` runs), subscribe to every
    advertised channel and collect until the server closes or ``deadline``: (channels by
    topic, [(topic, payload bytes)])."""
    ws = None
    while ws is None:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        try:
            ws = websocket.create_connection(f'ws://127.0.0.1:{port}',
                                             subprotocols=['foxglove.sdk.v1'], timeout=5)
        except OSError:
            time.sleep(0.05)
    channels, by_id, messages = {}, {}, []
    while time.monotonic() < deadline:
        try:
            frame = ws.recv()
        except websocket.WebSocketTimeoutException:
            if proc.poll() is not None:
                break
            continue                                      # the graph starting, numba compiling
        except websocket.WebSocketConnectionClosedException:
            break
        if not frame:
            break                                         # the run ended, the server closed
        if isinstance(frame, str):
            op = json.loads(frame)
            for channel in op.get('channels', []) if op['op'] == 'advertise' else []:
                channels[channel['topic']] = channel
                by_id[len(by_id) + 1] = channel
                ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                    {'id': len(by_id), 'channelId': channel['id']}]}))
            unknown = re.fullmatch(r'Unknown channel ID: (\d+)', op.get('message', ''))
            if op['op'] == 'status' and unknown:
                # foxglove-sdk 0.30's server can answer a subscription sent at once after a
                # channel's advertisement with "Unknown channel ID" (in a quarter to a half of
                # the replay test's runs here; the bridge had advertised the channel): a moment
                # later the same subscription is taken, so subscribe again, as a client would.
                channel_id = int(unknown.group(1))
                channel = next(c for c in by_id.values() if c['id'] == channel_id)
                time.sleep(0.05)
                by_id[len(by_id) + 1] = channel
                ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                    {'id': len(by_id), 'channelId': channel_id}]}))
        elif frame[0] == 0x01:
            sub_id = int.from_bytes(frame[1:5], 'little')
            messages.append((by_id[sub_id]['topic'], bytes(frame[13:])))
    return channels, messages


@pytest.mark.parametrize('port', ['70000', '0'])
def test_a_port_out_of_range_is_one_line(tmp_path, port):
    done = subprocess.run([*LEO, 'sim', '--days', '0.01', '--out', str(tmp_path / 'out'),
                           '--foxglove', port], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 2
    assert done.stderr == (f'leo sim: --foxglove: got {port}; allowed range [1, 65535] '
                           f'(a TCP port)\n')
    assert not (tmp_path / 'out').exists()


def test_a_port_in_use_is_one_line(tmp_path):
    taken = FoxgloveBridge(port=0)      # a server that holds the port
    try:
        port = taken.port
        done = subprocess.run([*LEO, 'sim', '--days', '0.01', '--out', str(tmp_path / 'out'),
                               '--foxglove', str(port)], cwd=ROOT, capture_output=True,
                              text=True, timeout=120, check=False)
    finally:
        taken.close()
    assert done.returncode == 2, done.stderr
    assert done.stderr.count('\n') == 1 and 'Traceback' not in done.stderr
    assert done.stderr.startswith(f'leo sim: --foxglove: port: cannot serve on 127.0.0.1:{port}')


@pytest.mark.slow
def test_a_run_is_served_live(tmp_path):
    """A ten-day run with --foxglove: a client that connects while it runs is advertised
    the graph's topics with their ros2msg schemas and cdr encoding, and the messages it
    subscribes to decode as those types (the relative states in ref/rtn). (Ten days, about
    ten seconds: the bridge looks for new topics every 0.5 s and then subscribes to them over
    DDS, and a two-day run once ended before any relative state reached the client.)"""
    port = _free_port()
    proc = subprocess.Popen([*LEO, 'sim', '--days', '10', '--out', str(tmp_path / 'run'),
                             '--no-progress', '--foxglove', str(port)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    try:
        channels, messages = _watch(port, proc, time.monotonic() + 120)
    finally:
        _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert 'leo sim: Foxglove: open ws://127.0.0.1:' in err
    relative = channels['/formation/leo1/relative']
    assert (relative['encoding'], relative['schemaEncoding'], relative['schemaName']) == (
        'cdr', 'ros2msg', 'nav_msgs/msg/Odometry')
    for topic in ('/clock', '/formation/ref/state', '/science/angles'):
        assert topic in channels, (sorted(channels), err)
        assert channels[topic]['schema'] == message_definition(channels[topic]['schemaName'])
    decoded = [deserialize_message(payload, message_class(channels[topic]['schemaName']))
               for topic, payload in messages if topic == '/formation/leo1/relative']
    assert decoded and all(m.header.frame_id == 'ref/rtn' for m in decoded)


def _write_small_bag(path, n=400):
    """/clock and leo1's relative state, one pair a minute, as a run records them."""
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from leo_bringup.bag import BagWriter, QosSpec
    epoch_s = 946684800
    writer = BagWriter(path, chunk_size=4096)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [QosSpec(history='keep_all')])
    writer.add_topic('/formation/leo1/relative', 'nav_msgs/msg/Odometry', [QosSpec()])
    payloads = set()
    for k in range(n):
        ns = (epoch_s + 60 * k) * 1_000_000_000
        clock = Clock()
        clock.clock = Time(sec=epoch_s + 60 * k, nanosec=0)
        writer.write('/clock', serialize_message(clock), ns)
        msg = Odometry()
        msg.header.stamp = Time(sec=epoch_s + 60 * k, nanosec=0)
        msg.header.frame_id = 'ref/rtn'
        msg.child_frame_id = 'leo1'
        msg.pose.pose.position.x = 1000.0 + k
        msg.pose.pose.orientation.w = 1.0
        data = serialize_message(msg)
        payloads.add(data)
        writer.write('/formation/leo1/relative', data, ns)
    writer.close()
    return payloads


def test_a_replay_is_served_live(tmp_path):
    """`leo bag play --foxglove PORT`: a client sees the played topics advertised with their
    ros2msg schemas and receives the bag's own CDR bytes."""
    bag = tmp_path / 'small.mcap'
    payloads = _write_small_bag(bag)
    port = _free_port()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    from leo_bringup.domains import allocate_domain
    with allocate_domain() as lease:
        # --delay: the client connects and subscribes before the 12 s of playback start.
        proc = subprocess.Popen([*LEO, 'bag', 'play', str(bag), '--rate', '2000', '--delay', '4',
                                 '--domain-id', str(lease.domain_id), '--foxglove', str(port),
                                 '--no-progress', '--disable-keyboard-controls'], cwd=ROOT,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True, env=env)
        try:
            channels, received = _watch(port, proc, time.monotonic() + 90)
        finally:
            _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert f'leo bag play: Foxglove: open ws://127.0.0.1:{port}' in err
    relative = channels['/formation/leo1/relative']
    assert (relative['encoding'], relative['schemaEncoding'], relative['schemaName']) == (
        'cdr', 'ros2msg', 'nav_msgs/msg/Odometry')
    assert relative['schema'] == message_definition('nav_msgs/msg/Odometry')
    served = [data for topic, data in received if topic == '/formation/leo1/relative']
    # Whatever part of the replay the client was subscribed for, byte for byte the bag's.
    assert served and set(served) <= payloads
