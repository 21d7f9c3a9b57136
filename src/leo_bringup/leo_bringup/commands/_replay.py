"""``leo sim --replay BAG --nodes science[,guidance]``: the options' checks and the call of
:func:`leo_bringup.replay.replay`."""

from __future__ import annotations

from leo_dynamics.validation import InputError


def check_replay_args(args) -> None:
    """One-line errors for options that do not go with a replay (before anything starts)."""
    if args.replay is None:
        used = '--nodes' if args.nodes is not None else '--set'
        raise InputError(used, 'applies only with --replay BAG')
    if args.processes:
        raise InputError('--processes', 'not supported with --replay (the replay runs in one '
                                        'process)')
    for option, value in (('--days', args.days), ('--max-dv', args.max_dv)):
        if value is not None:
            raise InputError(option, 'not used with --replay (the bag sets the states)')
    if getattr(args, 'namespace', None) is not None:
        raise InputError('--namespace', 'not used with --replay (a bag is replayed in the '
                                        'namespace it was recorded in)')
    from ..replay import parse_nodes, parse_settings
    parse_nodes(args.nodes or 'science')
    parse_settings(args.set)


def run_replay(args, out_dir, domain_id, progress):
    from ..replay import parse_nodes, parse_settings, replay
    return replay(args.replay, nodes=parse_nodes(args.nodes or 'science'),
                  scenario=args.scenario, settings=parse_settings(args.set),
                  controller=args.controller, out_dir=out_dir, domain_id=domain_id,
                  progress=progress, localhost_only=not args.no_localhost_only)
