"""controller_class imports only the module of the controller asked for (a run's start and
each --processes node process paid ~0.7 s for importing every controller), and finds what the
full registry finds: checked in fresh interpreters, whose sys.modules show what was imported."""

import json
import subprocess
import sys

from leo_guidance.controllers import controller_class, controller_names

_LOOKUP = '''
import json, sys
from leo_guidance.controllers import controller_class
cls = controller_class(sys.argv[1])
print(json.dumps({"cls": f"{cls.__module__}.{cls.__qualname__}", "name": cls.name,
                  "modules": sorted(m for m in sys.modules
                                    if m.startswith("leo_guidance.controllers."))}))
'''


def _fresh_lookup(name: str) -> dict:
    done = subprocess.run([sys.executable, '-c', _LOOKUP, name], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_asking_for_the_none_controller_imports_no_other_controller():
    got = _fresh_lookup('none')
    assert got['cls'] == 'leo_guidance.controllers.none.NoneController'
    assert got['modules'] == ['leo_guidance.controllers._sequence',
                              'leo_guidance.controllers.base', 'leo_guidance.controllers.none']


def test_each_built_in_name_gives_the_full_registrys_class():
    from leo_guidance import controllers
    # The built-in controllers (not a test's own registered in this process).
    names = [n for n in controller_names()
             if controller_class(n).__module__.startswith('leo_guidance.controllers.')]
    assert {'none', 'chao', 'impulsive-oe', 'deploy', 'scheduled'} <= set(names)
    every_module = len(controllers._builtin_modules()) + 2      # with base and _sequence
    for name in names:
        full = controller_class(name)
        got = _fresh_lookup(name)
        assert got['cls'] == f'{full.__module__}.{full.__qualname__}' and got['name'] == name
        module = full.__module__.rsplit('.', 1)[1]
        # Only its own module (and what it imports of the package), not every controller.
        assert f'leo_guidance.controllers.{module}' in got['modules']
        assert len(got['modules']) < every_module, (name, got['modules'])
