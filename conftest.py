"""Repository-wide pytest configuration.

Hypothesis explores new random examples on every local run; under CI (``CI`` set) it runs a
fixed, derandomized set so that a submission's result does not depend on the draw.

The nodes a test starts in the pytest process itself use the graph's Fast DDS profiles, as
every ``leo`` process does (``leo_dynamics.nodes.use_fastdds_profiles``; Fast DDS reads them
when the process's first participant is created, so before any test runs).
"""

import os

from hypothesis import settings

from leo_dynamics.nodes import use_fastdds_profiles

use_fastdds_profiles()

settings.register_profile('ci', derandomize=True, print_blob=True)
if os.environ.get('CI'):
    settings.load_profile('ci')
