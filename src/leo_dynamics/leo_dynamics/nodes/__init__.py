"""rclpy nodes of leo_dynamics, and the graph's shared names: topics, QoS, time stamps.

Topics (DESIGN.md; ``docs/graph.md`` describes the stepping protocol). Every graph topic is a
*relative* name, so a node's namespace (``-r __ns:=/formation_a``, ``Node(namespace=..)``,
``leo sim --namespace``) moves a whole formation; without one they resolve to the names
below. ``/clock`` (the ROS time source's) and ``/diagnostics`` (the ROS aggregator's) are
absolute; a namespaced run remaps ``/clock`` into its namespace (:func:`clock_remap`).

==========================================  ===================================  ==========
topic (resolved without a namespace)        type                                 QoS
==========================================  ===================================  ==========
``/clock``                                  rosgraph_msgs/Clock                  graph
``/formation/<sc>/state``                   nav_msgs/Odometry                    graph
``/formation/<sc>/maneuver``                geometry_msgs/Vector3Stamped         graph
``/formation/<sc>/maneuver_applied``        geometry_msgs/Vector3Stamped         graph
``/formation/<sc>/maneuver_rejected``       diagnostic_msgs/DiagnosticArray      graph
``/formation/<sc>/relative``                nav_msgs/Odometry (``ref/rtn``)      graph
``/guidance/<controller>/horizon``          diagnostic_msgs/DiagnosticArray      latched
``/propagator/status``                      diagnostic_msgs/DiagnosticArray      latched
``/diagnostics`` (absolute)                 diagnostic_msgs/DiagnosticArray      latched
``/<node>/_progress`` (hidden)              diagnostic_msgs/DiagnosticArray      progress
==========================================  ===================================  ==========

"graph" QoS is reliable, keep-all, volatile: nothing is dropped, and a writer whose readers
lag is held back by the middleware instead of overwriting samples. "latched" is reliable,
transient-local, keep-last 100, so a node that joins late still hears the latest
declaration. "progress" is reliable, transient-local, keep-last 1: the producers' cumulative
reports to the recorder (:class:`leo_dynamics.protocol.Progress`). The payloads of the
declarations, the status, the burns and the progress reports are defined once in
:mod:`leo_dynamics.protocol` and converted by :mod:`leo_dynamics.nodes.protocol`.
"""

from __future__ import annotations

import contextlib
import os
import struct

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: QoS of the data topics.
GRAPH_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: QoS of the declarations (horizons, status).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: QoS of the hidden progress reports (cumulative: only the latest matters).
PROGRESS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Longest a writer is held back by a reader that does not take its samples before the
#: publish fails [s] (a stopped node; a slow one only slows the writer down).
HOLD_BACK_LIMIT_S = 60.0

#: Fast DDS XML profiles of the graph's processes (discovery announcements, reliable
#: heartbeats; the file says why each value): :func:`use_fastdds_profiles`.
FASTDDS_PROFILES_FILE = os.path.join(os.path.dirname(__file__), 'fastdds_profiles.xml')
#: The variable Fast DDS 2.x (Jazzy's) reads its default XML profiles file from.
FASTDDS_PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def fastdds_profiles_file() -> str:
    """The Fast DDS profiles file of the graph's processes: the user's
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` when it is set (their profiles win), else
    :data:`FASTDDS_PROFILES_FILE`."""
    return os.environ.get(FASTDDS_PROFILES_VARIABLE) or FASTDDS_PROFILES_FILE


def use_fastdds_profiles() -> None:
    """Point this process's ``FASTRTPS_DEFAULT_PROFILES_FILE`` at
    :func:`fastdds_profiles_file`. Fast DDS reads it once per process, when its first
    participant is created: call this before ``rclpy.init``. Child processes are given it
    in their environment (``leo_bringup.domains.ros_environment``)."""
    os.environ[FASTDDS_PROFILES_VARIABLE] = fastdds_profiles_file()


def raw_publish(publisher):
    """``publisher``'s publish of already serialized bytes, without rclpy's per-call wrapper.

    ``Publisher.publish`` checks the argument's type and enters the handle's context on every
    call; the graph's nodes publish bytes they serialized themselves (hundreds of thousands of
    messages a run) from executor callbacks, with publishers that live as long as the node,
    so they call the handle's ``publish_raw`` directly. It raises ``RCLError`` as
    ``publish`` does (then :func:`publish_held_back`).
    """
    return publisher.handle.publish_raw


def publish_held_back(publisher, message, limit_s: float = HOLD_BACK_LIMIT_S) -> float:
    """Publish ``message`` on a reliable keep-all ``publisher`` whose history is full.

    Across processes Fast DDS refuses a sample ("cannot publish data") once a reader has not
    acknowledged enough of the earlier ones within the writer's blocking time: the reader
    lags, nothing is lost yet. Flow control means waiting for it: retry with a growing pause
    (1 ms up to 50 ms) until the publish goes through or ``limit_s`` has passed (then the
    last error is raised: that reader has stopped). Returns the time held back [s]. Call it
    only after a plain ``publish`` failed, so the usual path costs nothing.
    """
    import time

    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    began = time.monotonic()
    pause = 0.001
    while True:
        time.sleep(pause)
        try:
            publisher.publish(message)
            return time.monotonic() - began
        except _rclpy.RCLError:
            if time.monotonic() - began > limit_s:
                raise
        pause = min(2.0 * pause, 0.05)


#: The ROS time source's topic (absolute; a namespaced run remaps it, :func:`clock_remap`).
CLOCK_TOPIC = '/clock'
#: The ROS diagnostics aggregator's topic (absolute: every formation's statuses meet there,
#: each named after its node's fully qualified name).
DIAGNOSTICS_TOPIC = '/diagnostics'
STATUS_TOPIC = 'propagator/status'
#: The propagator's echo to itself that paces its steps (hidden: a name part starts with _,
#: so recorders skip it as rosbag2 does hidden topics).
PACE_TOPIC = 'propagator/_pace'


def normalize_namespace(namespace: str | None) -> str:
    """A ROS namespace as rcl writes it: ``''`` for none (``None``, ``''``, ``'/'``), else
    ``/a/b`` (a leading ``/`` added, a trailing one dropped). Raises ``ValueError`` naming
    ``namespace`` and the allowed characters for a name rcl would refuse."""
    if not namespace or namespace == '/':
        return ''
    ns = '/' + namespace.strip('/')
    from rclpy.validate_namespace import validate_namespace
    from rclpy.exceptions import InvalidNamespaceException
    try:
        validate_namespace(ns)
    except InvalidNamespaceException as err:
        raise ValueError(f'namespace: {namespace!r} is not a ROS namespace (parts of '
                         f'[A-Za-z0-9_], not starting with a digit, no "__": '
                         f'{" ".join(str(err).split())})') from None
    return ns


def absolute(topic: str, namespace: str | None = '') -> str:
    """The fully qualified name a node in ``namespace`` gives the relative ``topic`` (rcl's
    expansion: ``/<namespace>/<topic>``); an absolute ``topic`` is returned as it is. The
    names the recorder, the bag, the readers and replay look for."""
    if topic.startswith('/'):
        return topic
    return f'{normalize_namespace(namespace)}/{topic}'


def clock_remap(namespace: str | None) -> list[str]:
    """The ROS arguments that move ``/clock`` into ``namespace`` (``-r /clock:=/<ns>/clock``:
    rcl remaps the propagator's publisher and every node's time source alike), so two
    formations in one domain keep separate sim time; ``[]`` without a namespace."""
    ns = normalize_namespace(namespace)
    return ['--ros-args', '-r', f'{CLOCK_TOPIC}:={ns}{CLOCK_TOPIC}'] if ns else []


def clock_topic(namespace: str | None) -> str:
    """The sim-time topic of a run in ``namespace`` (``/clock`` without one)."""
    return f'{normalize_namespace(namespace)}{CLOCK_TOPIC}'


def state_topic(sc: str) -> str:
    return f'formation/{sc}/state'


def maneuver_topic(sc: str) -> str:
    return f'formation/{sc}/maneuver'


def applied_topic(sc: str) -> str:
    return f'formation/{sc}/maneuver_applied'


def rejected_topic(sc: str) -> str:
    return f'formation/{sc}/maneuver_rejected'


def relative_topic(sc: str) -> str:
    return f'formation/{sc}/relative'


def relative_child_frame(sc: str) -> str:
    """The child frame of ``sc``'s relative state (``formation/<sc>/relative``, parent
    ``<ref>/rtn``): a frame at ``sc`` with axes parallel to the reference's RTN frame, so the
    Odometry twist, expressed in the child frame, is the RTN relative velocity. Not ``<sc>``,
    the child of ``eci`` in the inertial state: a TF frame has one parent."""
    return f'{sc}/relative'


def horizon_topic(controller: str) -> str:
    """The controller's horizon topic: ``-`` written ``_``, a sequence's ``,`` as ``__``."""
    return f'guidance/{controller.replace("-", "_").replace(",", "__")}/horizon'


def set_stamp(stamp, ns: int) -> None:
    """Fill a builtin_interfaces/Time from nanoseconds since the Unix epoch."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def stamp_ns(stamp) -> int:
    """Nanoseconds since the Unix epoch of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def clock_cdr(ns: int) -> bytes:
    """A serialized rosgraph_msgs/Clock (XCDR1 little endian) at ``ns`` ns since the Unix
    epoch: what the propagator and the player publish without building a message."""
    return b'\x00\x01\x00\x00' + struct.pack('<iI', *divmod(int(ns), 1_000_000_000))


#: Longest a node process's DDS teardown may take before the process leaves without it [s].
TEARDOWN_LIMIT_S = 20.0


@contextlib.contextmanager
def bounded_teardown(limit_s: float = TEARDOWN_LIMIT_S):
    """Leave the process (status 1, every thread's stack on stderr) if the block is not done
    within ``limit_s``.

    Fast DDS 2.14 can hang while it destroys a participant: the destroying thread waits,
    spinning and holding the GIL, in ``DomainParticipant::set_listener`` for a discovery
    callback (a remote reader's removal) that is itself blocked on a lock. Seen once, when
    two node processes were stopped at the same moment: the guidance process spun at 100 %
    of a core for over half an hour. No Python thread can run then, so the watchdog is
    faulthandler's, a C thread. Only for the end of a node's own process: it is the
    process's one ``faulthandler.dump_traceback_later``.
    """
    import faulthandler
    faulthandler.dump_traceback_later(limit_s, exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def spin_main(make_node, args=None, done=lambda node: False) -> None:
    """Body of a node's ``ros2 run``-style ``main``: init, spin until ``done(node)`` or an
    interrupt, clean up (one copy for every node's entry point). A bad ROS argument or
    parameter ends it with one line on stderr and status 2 (the CLI's contract, no
    traceback); a node that ends with a ``failure`` (already logged) exits with status 1."""
    import re
    import sys

    import rclpy
    from rclpy.exceptions import NameValidationException, ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    argv = sys.argv if args is None else args
    prog = os.path.basename(argv[0]) if argv else 'node'

    def bad_input(err) -> SystemExit:
        # rcl appends its C source locations (", at /project/src/parser.c:271"): dropped.
        text = re.sub(r',? at \S+:\d+', '', ' '.join(str(err).split()))
        sys.stderr.write(f'{prog}: {text}\n')
        return SystemExit(2)

    use_fastdds_profiles()
    try:
        rclpy.init(args=args)
    except _rclpy.RCLError as err:  # an unreadable --params-file, a malformed --ros-args
        raise bad_input(err) from None
    node = None
    failed = False
    try:
        try:
            node = make_node()
        except (ValueError, TypeError, ParameterException, NameValidationException) as err:
            raise bad_input(err) from None
        while rclpy.ok() and not done(node):
            rclpy.spin_once(node, timeout_sec=0.1)
        failed = bool(getattr(node, 'failure', None))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        with bounded_teardown():
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    if failed:
        raise SystemExit(1)
