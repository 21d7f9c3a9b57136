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
