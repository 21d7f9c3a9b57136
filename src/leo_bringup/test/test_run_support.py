"""Domain leases, the progress line and summary.json, without starting any node."""

import io
import json
import math
import os

import numpy as np
import pytest

from leo_dynamics.nodes import (FASTDDS_PROFILES_FILE, FASTDDS_PROFILES_VARIABLE,
                                use_fastdds_profiles)
from leo_dynamics.timescales import EpochClock
from leo_dynamics.validation import InputError
from leo_bringup.domains import DOMAIN_RANGE, allocate_domain, ros_environment
from leo_bringup.progress import ProgressBar
from leo_bringup.summary import rejections_block, spacecraft_block, write_summary


def test_leases_never_share_a_domain(tmp_path, monkeypatch):
    monkeypatch.setenv('LEO_DOMAIN_LOCK_DIR', str(tmp_path))
    first, second = allocate_domain(), allocate_domain()
    assert first.domain_id != second.domain_id
    assert DOMAIN_RANGE[0] <= first.domain_id <= DOMAIN_RANGE[1]
    with pytest.raises(InputError, match=f'^domain_id: domain {first.domain_id} is in use'):
        allocate_domain(first.domain_id)
    first.release()
    again = allocate_domain(first.domain_id)          # free once released
    assert again.domain_id == first.domain_id
    again.release()
    second.release()


def test_every_domain_taken_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setenv('LEO_DOMAIN_LOCK_DIR', str(tmp_path))
    monkeypatch.setattr('leo_bringup.domains.DOMAIN_RANGE', (5, 6))
    leases = [allocate_domain(), allocate_domain()]
    assert sorted(lease.domain_id for lease in leases) == [5, 6]
    with pytest.raises(RuntimeError, match='every ROS domain 5..6 is in use'):
        allocate_domain()
    for lease in leases:
        lease.release()


def test_domain_id_out_of_range_names_the_field():
    with pytest.raises(InputError, match=r'^domain_id: got 300; allowed range \[0, 232\]'):
        allocate_domain(300)


def test_ros_environment(monkeypatch):
    monkeypatch.delenv(FASTDDS_PROFILES_VARIABLE, raising=False)
    assert ros_environment(7) == {'ROS_DOMAIN_ID': '7', 'ROS_AUTOMATIC_DISCOVERY_RANGE':
                                  'LOCALHOST',
                                  'FASTRTPS_DEFAULT_PROFILES_FILE': FASTDDS_PROFILES_FILE}
    assert ros_environment(7, localhost_only=False) == {
        'ROS_DOMAIN_ID': '7', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
        'FASTRTPS_DEFAULT_PROFILES_FILE': FASTDDS_PROFILES_FILE}
    # A user's own Fast DDS profiles win, in this process and in the children.
    monkeypatch.setenv(FASTDDS_PROFILES_VARIABLE, '/etc/my_profiles.xml')
    assert ros_environment(7)[FASTDDS_PROFILES_VARIABLE] == '/etc/my_profiles.xml'
    use_fastdds_profiles()
    assert os.environ[FASTDDS_PROFILES_VARIABLE] == '/etc/my_profiles.xml'
    monkeypatch.delenv(FASTDDS_PROFILES_VARIABLE)
    use_fastdds_profiles()
    assert os.environ[FASTDDS_PROFILES_VARIABLE] == FASTDDS_PROFILES_FILE


def test_progress_line_shows_sim_wall_and_real_time_factor():
    line = ProgressBar.line(43200.0, 86400.0, 2.0, width=10)
    assert line.startswith('[#####     ]')
    assert '0.500/1.000 d' in line and 'wall     2.0 s' in line and 'x 21,600 real time' in line
    # Still starting (nothing simulated yet): no real-time factor rather than "x 0".
    assert ProgressBar.line(0.0, 86400.0, 1.5).endswith('x - real time')


def test_progress_on_a_pipe_writes_a_line_per_tenth():
    stream = io.StringIO()
    bar = ProgressBar(stream=stream)
    for k in range(101):
        bar(k * 864.0, 86400.0, 0.01 * (k + 1))
    assert len(stream.getvalue().splitlines()) == 11


def test_spacecraft_block_sums_burn_magnitudes():
    clock = EpochClock('2000-01-01T00:00:00Z')
    applied = [('leo1', 90.0, np.array([0.0, 0.003, 0.004])),
               ('leo1', 4000.0, np.array([0.01, 0.0, 0.0]))]
    block = spacecraft_block(('leo1', 'leo2'), applied, 2.0, clock)
    assert block['leo1']['dv_total_m_s'] == pytest.approx(0.015, rel=1e-15)
    assert block['leo1']['dv_per_day_m_s'] == pytest.approx(0.0075, rel=1e-15)
    assert block['leo1']['burns'] == 2
    assert block['leo1']['maneuvers'][0]['epoch_utc'] == '2000-01-01T00:01:30Z'
    assert block['leo2'] == {'dv_total_m_s': 0.0, 'dv_per_day_m_s': 0.0, 'burns': 0,
                             'maneuvers': []}


def test_summary_is_written_as_strict_json(tmp_path):
    rejections = rejections_block([('leo1', math.nan, (math.nan, 0.0, 1.0), 'eci', 'bad')])
    path = write_summary(tmp_path / 'summary.json', {'rejections': rejections,
                                                     'value': np.float64(1.5)})
    document = json.loads(path.read_text())   # NaN is not JSON: written as null
    assert document == {'rejections': [{'sc': 'leo1', 'epoch_s': None,
                                        'dv_m_s': [None, 0.0, 1.0], 'frame': 'eci',
                                        'reason': 'bad'}], 'value': 1.5}
    assert not (tmp_path / 'summary.json.tmp').exists()


def test_progress_on_a_terminal_ends_its_line_once():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    bar = ProgressBar(stream=stream)
    bar(86400.0, 86400.0, 1.0)
    bar.close()
    bar.close()                       # leo sim closes again on its way out
    assert stream.getvalue().startswith('\r[') and stream.getvalue().count('\n') == 1
