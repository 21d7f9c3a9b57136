"""The graph's Fast DDS profiles (leo_dynamics/nodes/fastdds_profiles.xml): Fast DDS itself
parses them. What they buy (no 3 s stalls, a start without 3 s discovery waits) is measured by
``scripts/bench processes``, not here."""

import os
import subprocess
import sys
from pathlib import Path

from leo_dynamics.nodes import FASTDDS_PROFILES_FILE, FASTDDS_PROFILES_VARIABLE
from leo_bringup.domains import allocate_domain, ros_environment


def test_fast_dds_reads_the_shipped_profiles_without_an_error(tmp_path):
    """Fast DDS parses the shipped profiles file (it prints XMLPARSER errors for a tag or
    value it does not know, and ignores that profile): a participant is created with it in a
    fresh process, whose output (Fast DDS logs to stdout) must hold no parser message; a
    damaged copy proves the check sees one."""
    script = ('import rclpy; rclpy.init(); n = rclpy.create_node("profiles_check"); '
              'n.destroy_node(); rclpy.shutdown(); print("created")')
    text = Path(FASTDDS_PROFILES_FILE).read_text()
    assert '<heartbeatPeriod>' in text and '<leaseAnnouncement>' in text

    def participant_output(path) -> str:
        lease = allocate_domain()
        try:
            env = dict(os.environ, **ros_environment(lease.domain_id))
            env[FASTDDS_PROFILES_VARIABLE] = str(path)
            done = subprocess.run([sys.executable, '-c', script], env=env, capture_output=True,
                                  text=True, timeout=60)
        finally:
            lease.release()
        assert done.returncode == 0 and 'created' in done.stdout, done.stderr
        return done.stdout + done.stderr

    assert 'XMLPARSER' not in participant_output(FASTDDS_PROFILES_FILE)
    damaged = tmp_path / 'damaged.xml'
    damaged.write_text(text.replace('<sec>0</sec><nanosec>20000000</nanosec>',
                                    '<sek>0</sek><nanosec>20000000</nanosec>'))
    assert 'XMLPARSER' in participant_output(damaged)


#: One process, one KEEP_ALL reliable publisher and a raw subscription on the graph's QoS, in
#: the graph's EventsExecutor: BURST messages published before the executor takes any, then
#: spun for 2 s; prints how many arrived.
_BURST_SCRIPT = '''
import sys, time
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64
from leo_dynamics.nodes import GRAPH_QOS, raw_publish
from leo_bringup.runner import events_executor
context = Context()
rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
sender, receiver = Node('burst_sender', context=context), Node('burst_receiver', context=context)
pub = sender.create_publisher(Float64, '/burst', GRAPH_QOS)
got = []
receiver.create_subscription(Float64, '/burst', got.append, GRAPH_QOS, raw=True)
executor = events_executor(context)
executor.add_node(sender)
executor.add_node(receiver)
deadline = time.monotonic() + 10
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.01)
send = raw_publish(pub)
for i in range(int(sys.argv[1])):
    send(serialize_message(Float64(data=float(i))))
deadline = time.monotonic() + 2
while time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.01)
print('received', len(got))
'''


def test_a_burst_beyond_fast_dds_default_sample_limit_all_arrives_in_one_process(tmp_path):
    """6000 messages on one topic published in one go, before the executor takes any (as a
    science node publishes the outputs a lagging worker sends back at once), all reach the
    subscriber with the shipped profiles. Without their reader resource limits Fast DDS's
    default history limit (5000 samples) keeps exactly the first 5000 and drops the rest
    without an error or a resend (seen in 3 of 54 ten-day runs as a recorder 312 to 2872
    science records short): the same burst then arrives 5000 times."""
    text = Path(FASTDDS_PROFILES_FILE).read_text()
    start, end = text.index('<topic>'), text.index('</topic>') + len('</topic>')
    assert '<max_samples>0</max_samples>' in text[start:end]
    default_limits = tmp_path / 'without_reader_limits.xml'
    default_limits.write_text(text[:start] + text[end:])

    def received(profiles, burst=6000) -> int:
        lease = allocate_domain()
        try:
            env = dict(os.environ, **ros_environment(lease.domain_id))
            env[FASTDDS_PROFILES_VARIABLE] = str(profiles)
            done = subprocess.run([sys.executable, '-c', _BURST_SCRIPT, str(burst)], env=env,
                                  capture_output=True, text=True, timeout=120)
        finally:
            lease.release()
        assert done.returncode == 0, done.stderr
        assert 'XMLPARSER' not in done.stdout + done.stderr
        return int(done.stdout.split('received')[-1])

    assert received(FASTDDS_PROFILES_FILE) == 6000
    assert received(default_limits) == 5000
