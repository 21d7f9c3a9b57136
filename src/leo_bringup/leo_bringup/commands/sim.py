"""``leo sim``: run the node graph headless; writes ``DIR/run.mcap`` and ``DIR/summary.json``.

A thin shell over :func:`leo_bringup.runner.run`. Exit status 0 when the run finished, 2 for
bad input (nothing started), 1 when the run failed (the bag and summary are still written),
128 + signal number when SIGINT or SIGTERM stopped it (bag and summary finalised).
"""

from __future__ import annotations

import contextlib
import sys

from ._common import print_json


def register(subparsers) -> None:
    from ..scenario import DEFAULT_SCENARIO
    parser = subparsers.add_parser(
        'sim', help='run the formation graph headless and record it',
        description='Run a scenario through the node graph (propagator, guidance, science, '
                    'recorder) on sim time and write DIR/run.mcap and DIR/summary.json.')
    parser.add_argument('--scenario', default=None,
                        help=f'shipped scenario name or YAML path (default {DEFAULT_SCENARIO}; '
                             f'with --replay: the bag\'s, from summary.json beside it)')
    parser.add_argument('--days', type=float, default=None,
                        help='simulated days, (0, 366] (default: the scenario\'s)')
    parser.add_argument('--controller', default=None,
                        help='a controller (listed below), a sequence such as deploy,chao '
                             '(each hands over to the next), or external:NAME (any ROS 2 '
                             'node speaking the horizon protocol); default: the scenario\'s')
    parser.add_argument('--out', default=None, help='output directory (default: the '
                        'scenario\'s output.dir or runs/latest)')
    parser.add_argument('--processes', action='store_true',
                        help='run each node in its own process (same DDS domain)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID to use (default: a free one is leased)')
    parser.add_argument('--namespace', default=None, metavar='NS',
                        help='ROS namespace of every node of the run (e.g. /formation_a): the '
                             'topics resolve under it and /clock is remapped to NS/clock, so '
                             'formations in other namespaces can share the --domain-id '
                             '(default: none)')
    parser.add_argument('--no-localhost-only', action='store_true',
                        help='let DDS discovery reach beyond this host')
    parser.add_argument('--controller-timeout', type=float, default=30.0, metavar='S',
                        help='longest wait for a controller, wall-clock seconds (default 30)')
    parser.add_argument('--max-dv', type=float, default=None, metavar='M_S',
                        help='largest accepted burn [m/s] (default 50)')
    parser.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None,
                        metavar='PORT', help='also serve every topic live over Foxglove\'s '
                        'WebSocket protocol on PORT (default 8765): open ws://HOST:PORT in '
                        'Foxglove (layout: foxglove/)')
    parser.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                        help='interface the Foxglove server listens on (default 127.0.0.1; '
                             '0.0.0.0 for every interface, or tunnel: ssh -L 8765:localhost:8765)')
    parser.add_argument('--replay', default=None, metavar='BAG',
                        help='re-run --nodes on this recorded bag\'s states instead of the '
                             'propagator and record a new bag (leo_bringup.replay)')
    parser.add_argument('--nodes', default=None, metavar='LIST',
                        help='with --replay: science and/or guidance, comma separated '
                             '(default science)')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='with --replay: a science or controller setting, e.g. '
                             'science.quadrature=chebyshev or controller.params.period_s=3600 '
                             '(repeatable)')
    parser.add_argument('--no-progress', action='store_true', help='no progress line')
    parser.add_argument('--json', action='store_true', help='print summary.json on stdout')
    parser.set_defaults(handler=handle)
    # The lists are built only when help is shown: loading every controller costs 0.5 s,
    # which every other leo call would pay.
    plain_help = parser.format_help

    def format_help():
        from leo_guidance.controllers import controller_names
        from ..scenario import scenario_names
        parser.epilog = (f'scenarios: {", ".join(scenario_names())} (or a YAML path); '
                         f'controllers: {", ".join(controller_names())}')
        return plain_help()
    parser.format_help = format_help


#: run()'s argument names -> the options a user typed, for error messages.
_OPTIONS = {'days': '--days', 'controller': '--controller', 'domain_id': '--domain-id',
            'controller_timeout_s': '--controller-timeout', 'max_dv_m_s': '--max-dv',
            'out_dir': '--out', 'namespace': '--namespace'}


def handle(args) -> int:
    from ..domains import check_domain_id
    from ..runner import DEFAULT_OUT_DIR, as_scenario
    if args.domain_id is not None:   # before Fast DDS sees it
        check_domain_id('--domain-id', args.domain_id)
    from ..scenario import DEFAULT_SCENARIO
    if args.replay is not None or args.nodes is not None or args.set:
        from ._replay import check_replay_args
        check_replay_args(args)
        scenario = None
        out_dir = args.out or DEFAULT_OUT_DIR
    else:
        scenario = as_scenario(args.scenario or DEFAULT_SCENARIO)
        out_dir = args.out or scenario.output_dir or DEFAULT_OUT_DIR
    with contextlib.ExitStack() as stack:
        domain_id = args.domain_id
        if args.foxglove is not None:
            domain_id = _serve_foxglove(stack, args, domain_id)
        return _run(args, scenario, out_dir, domain_id)


def _serve_foxglove(stack, args, domain_id):
    """Start the Foxglove bridge on the run's domain and return the domain. Without
    --domain-id a free one is leased while the bridge starts and handed back just before the
    run leases it again (run() leases its own domain; the window is the run's argument
    checks, milliseconds)."""
    from ..domains import allocate_domain
    from ..foxglove_bridge import bridge_process
    lease = allocate_domain() if domain_id is None else None
    try:
        if lease is not None:
            domain_id = lease.domain_id
        url = stack.enter_context(bridge_process(domain_id, args.foxglove, args.foxglove_host,
                                                 localhost_only=not args.no_localhost_only))
    finally:
        if lease is not None:
            lease.release()
    sys.stderr.write(f'leo sim: Foxglove: open {url} (Open connection -> Foxglove WebSocket)\n')
    return domain_id


def _run(args, scenario, out_dir, domain_id) -> int:
    from leo_dynamics.validation import InputError
    from ..progress import ProgressBar
    from ..runner import RunInterrupted, run
    bar = None if args.no_progress else ProgressBar()
    try:
        try:
            if args.replay is not None:
                from ._replay import run_replay
                result = run_replay(args, out_dir, domain_id, bar)
            else:
                result = run(scenario, days=args.days, controller=args.controller,
                             out_dir=out_dir, processes=args.processes,
                             domain_id=domain_id, progress=bar,
                             controller_timeout_s=args.controller_timeout,
                             max_dv_m_s=args.max_dv,
                             localhost_only=not args.no_localhost_only,
                             namespace=args.namespace or '')
        except InputError as err:
            if err.field in _OPTIONS:   # name the option, not the API argument
                raise InputError(_OPTIONS[err.field], err.message) from None
            raise
    except RunInterrupted as err:
        if bar is not None:
            bar.close()
        sys.stderr.write(f'leo sim: {err}\n')
        return 128 + int(err.signum)
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print_json(result.summary)
    else:
        s = result.summary
        what = f'{s["scenario"]} with controller {s["controller"]}'
        if 'replay' in s:
            replayed = s['replay']
            what = f'{",".join(replayed["nodes"])} replayed on {replayed["source_bag"]} ({what})'
        sys.stderr.write(f'leo sim: {what}: '
                         f'{s["days"]:g} d in {s["wall_s"]:.1f} s, {s["messages"]} messages '
                         f'-> {result.bag_path}, {result.summary_path}\n')
    return 0
