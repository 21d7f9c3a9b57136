"""bounded_teardown: a node process whose DDS teardown hangs leaves after the limit, with its
threads' stacks on stderr, instead of spinning for ever (leo_dynamics.nodes)."""

import subprocess
import sys
import time

SCRIPT = '''
import sys, time
from leo_dynamics.nodes import bounded_teardown
with bounded_teardown({limit}):
    time.sleep({sleep})      # a teardown that takes this long
print("left the block")
'''


def _run(limit, sleep):
    began = time.monotonic()
    done = subprocess.run([sys.executable, '-c', SCRIPT.format(limit=limit, sleep=sleep)],
                          capture_output=True, text=True, timeout=60)
    return done, time.monotonic() - began


def test_a_hung_teardown_ends_the_process_after_the_limit_with_its_stacks():
    done, wall = _run(limit=0.5, sleep=30)
    assert done.returncode == 1
    assert 'left the block' not in done.stdout
    assert 'Timeout' in done.stderr
    assert '<string>' in done.stderr          # the main thread's stack, at the sleep
    assert wall < 20.0                        # 0.5 s and the interpreter's start, not 30 s


def test_a_teardown_within_the_limit_is_left_alone():
    done, _wall = _run(limit=5.0, sleep=0.2)
    assert done.returncode == 0 and done.stdout.strip() == 'left the block'
    assert done.stderr == ''
