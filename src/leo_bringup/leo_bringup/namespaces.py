"""A run's ROS namespace as its bag tells it, for the readers of a bag (summary, export,
report, replay, the player).

A run started with ``leo sim --namespace /formation_a`` records its topics under the
namespace (``/formation_a/formation/leo1/state``, ``/formation_a/clock``); its bag's ``leo``
metadata record names the namespace (``namespace``, ``/`` for none). A bag without that key
(older bags, a bag another recorder wrote) is read from its topic names: the common prefix
of its ``.../formation/<sc>/state`` topics.
"""

from __future__ import annotations

import re
from typing import Iterable

from leo_dynamics.nodes import absolute, normalize_namespace

_STATE = re.compile(r'^(.*)/formation/[^/]+/state$')


def namespace_of_topics(names: Iterable[str]) -> str:
    """The namespace of a run's topic names (``''`` for none or when the state topics do
    not agree on one)."""
    found = {m.group(1) for name in names if (m := _STATE.match(name))}
    return found.pop() if len(found) == 1 else ''


def bag_namespace(bag_path, topic_names: Iterable[str] | None = None) -> str:
    """The namespace of the run a bag recorded (``''`` for none): its ``leo`` metadata
    record's ``namespace``, else what its topic names (``topic_names``, or the bag's own)
    show."""
    from .replay import read_bag_metadata
    meta = read_bag_metadata(bag_path)
    if 'namespace' in meta:
        try:
            return normalize_namespace(meta['namespace'])
        except ValueError:
            pass
    if topic_names is None:
        from .bag import bag_info
        topic_names = [t.name for t in bag_info(bag_path).topics]
    return namespace_of_topics(topic_names)


def in_namespace(topic: str, namespace: str) -> str:
    """``topic`` (a relative name, or an absolute one written without a namespace such as
    ``/formation/leo1/state``) as recorded by a run in ``namespace``; ``/diagnostics`` stays
    as it is (the aggregator's topic is shared)."""
    from leo_dynamics.nodes import DIAGNOSTICS_TOPIC
    if topic == DIAGNOSTICS_TOPIC:
        return topic
    return absolute(topic.lstrip('/'), namespace)


def without_namespace(topic: str, namespace: str) -> str:
    """The name ``topic`` of a run in ``namespace`` would have without one."""
    ns = normalize_namespace(namespace)
    return topic[len(ns):] if ns and topic.startswith(ns + '/') else topic
