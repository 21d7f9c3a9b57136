"""Live topics over Foxglove's WebSocket protocol, with Foxglove's own server (foxglove-sdk).

A headless run on a server can be watched from Foxglove on a laptop: ``leo sim --foxglove
[PORT]`` starts this bridge beside the graph, and Foxglove's "Open connection" -> "Foxglove
WebSocket" -> ``ws://HOST:PORT`` shows every topic (``foxglove/README.md``; through an SSH
tunnel, ``ssh -L 8765:localhost:8765 server``).

- :class:`FoxgloveBridge` (no ROS): the WebSocket server and one channel per topic, message
  encoding ``cdr``, schema encoding ``ros2msg`` with the full definition rosbag2 stores
  (:func:`leo_bringup.bag.message_definition`), so Foxglove decodes the raw bytes as it does
  a bag's; messages are forwarded untouched, logged at sim time (the latest ``/clock``), and
  the server broadcasts that time (the Time capability) so Foxglove's clock is sim time.
- :class:`FoxgloveBridgeNode`: a raw rclpy subscription per topic (given, or every topic the
  graph shows, looked for every ``discover_period_s``), best effort: a reader that cannot
  keep up is dropped samples, never holds the graph's reliable writers back.

Parameters: :data:`PARAMETERS`; ``discover_period_s`` is writable while it runs, the server's
``port``, ``host`` and ``topics`` are read-only.
"""

from __future__ import annotations

import contextlib
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from leo_dynamics.nodes.parameters import Param, ParameterTable, declare
from leo_dynamics.validation import InputError

from .bag import message_definition

#: Foxglove's default WebSocket port.
DEFAULT_PORT = 8765
#: What the node logs once its server listens (``bridge_process`` waits for it).
LISTENING = 'Foxglove WebSocket server listening on'
#: Shortest wall-clock interval between two time broadcasts [s] (a headless run publishes
#: /clock thousands of times a second; a viewer needs a few updates a second).
TIME_BROADCAST_S = 0.05
#: The bridge's reader QoS: never a reason for a writer to wait.
BRIDGE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)


def clock_ns(cdr: bytes) -> int:
    """The time of a serialized rosgraph_msgs/Clock [ns since the Unix epoch]: after the
    4-byte CDR encapsulation header, int32 sec and uint32 nanosec (little endian, XCDR1)."""
    sec, nanosec = struct.unpack_from('<iI', cdr, 4)
    return sec * 1_000_000_000 + nanosec


class FoxgloveBridge:
    """A Foxglove WebSocket server forwarding serialized ROS 2 messages (no ROS here).

    Parameters
    ----------
    port : int
        TCP port; 0 picks a free one (read :attr:`port`).
    host : str
        Interface to listen on (``127.0.0.1``: this host only; ``0.0.0.0``: every interface).
    name : str
        The server's name, shown by Foxglove.
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = '127.0.0.1', name: str = 'leo'):
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=int(port),
                                                 capabilities=[Capability.Time],
                                                 context=self._context)
        except RuntimeError as err:   # FoxgloveError: the port is taken, the host unknown
            raise InputError('port', f'cannot serve on {host}:{port}: {err}') from None
        self._channels: dict[str, Channel] = {}
        self.time_ns = 0
        self._broadcast_at = 0.0
        self.forwarded = 0

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self._server.port

    @property
    def topics(self) -> dict[str, str]:
        """topic -> type name of the channels advertised."""
        return {topic: channel.schema_name() for topic, channel in self._channels.items()}

    def add_topic(self, topic: str, type_name: str) -> None:
        """Advertise ``topic`` (``pkg/msg/Type``) as a ``cdr`` channel with its ``ros2msg``
        schema; a topic already advertised is left as it is."""
        if topic in self._channels:
            return
        schema = Schema(name=type_name, encoding='ros2msg',
                        data=message_definition(type_name).encode())
        self._channels[topic] = Channel(topic, schema=schema, message_encoding='cdr',
                                        context=self._context)

    def set_time(self, t_ns: int) -> None:
        """Sim time [ns since the Unix epoch]: the log time of what follows, broadcast to the
        clients at most every :data:`TIME_BROADCAST_S` of wall time."""
        self.time_ns = int(t_ns)
        now = time.monotonic()
        if now - self._broadcast_at >= TIME_BROADCAST_S:
            self._broadcast_at = now
            self._server.broadcast_time(self.time_ns)

    def forward(self, topic: str, cdr: bytes, log_time_ns: int | None = None) -> None:
        """Send one serialized message of an advertised topic to the clients subscribed to it
        (logged at ``log_time_ns``, by default the latest sim time)."""
        self._channels[topic].log(cdr, log_time=self.time_ns if log_time_ns is None
                                  else int(log_time_ns))
        self.forwarded += 1

    def close(self) -> None:
        """Stop the server (idempotent)."""
        for channel in self._channels.values():
            channel.close()
        self._channels.clear()
        self._server.stop()


#: The node's parameters, its one definition (descriptors, start checks, yaml file:
#: config/foxglove_bridge.yaml). Writable while it runs: discover_period_s; the server's
#: port, host and topics are read-only (fixed when it starts listening).
PARAMETERS = ParameterTable(
    Param('port', DEFAULT_PORT, 'WebSocket port (0: a free one)', '', '[0, 65535]'),
    Param('host', '127.0.0.1', 'interface to listen on (0.0.0.0: every interface)'),
    Param('topics', [''], "topics to serve ('': every topic the graph shows)"),
    Param('discover_period_s', 0.5, 'how often the graph is looked at for new topics',
          's, wall clock', '(0, inf)', read_only=False),
)


class FoxgloveBridgeNode(Node):
    """Serves the graph's topics over Foxglove's WebSocket protocol (see the module).

    ``topics`` (a mapping topic -> type name) fixes the set; without it the node discovers
    every topic of the graph but the hidden ones (``/propagator/_pace``) and its own.
    """

    def __init__(self, topics: Mapping[str, str] | None = None, *,
                 node_name: str = 'foxglove_bridge', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        p = declare(self, PARAMETERS, self._on_parameters)
        self._discover_timer = None
        self.bridge = FoxgloveBridge(p['port'], p['host'])
        self.get_logger().info(f'{LISTENING} {p["host"]}:{self.bridge.port}')
        self._wanted = {t for t in p['topics'] if t}
        self._served: dict[str, object] = {}
        self.create_subscription(_message_class('rosgraph_msgs/msg/Clock'), '/clock',
                                 lambda cdr: self.bridge.set_time(clock_ns(cdr)), BRIDGE_QOS,
                                 raw=True)
        for topic, type_name in (topics or {}).items():
            self.add_topic(topic, type_name)
        if topics is None:
            self._discover()
            self._discover_timer = self.create_timer(p['discover_period_s'], self._discover)

    def _on_parameters(self, changed: dict) -> None:
        """``discover_period_s`` set while it runs: the discovery timer restarts with it."""
        if self._discover_timer is not None:
            self.destroy_timer(self._discover_timer)
            self._discover_timer = self.create_timer(changed['discover_period_s'],
                                                     self._discover)

    @property
    def port(self) -> int:
        return self.bridge.port

    def add_topic(self, topic: str, type_name: str) -> None:
        """Serve ``topic`` from now on: a channel and a raw subscription."""
        if topic in self._served:
            return
        self.bridge.add_topic(topic, type_name)
        self._served[topic] = self.create_subscription(
            _message_class(type_name), topic,
            lambda cdr, topic=topic: self.bridge.forward(topic, cdr), BRIDGE_QOS, raw=True)

    def _discover(self) -> None:
        from .recorder import is_hidden_topic
        for topic, types in self.get_topic_names_and_types():
            if (topic in self._served or is_hidden_topic(topic) or len(types) != 1
                    or (self._wanted and topic not in self._wanted)):
                continue
            try:
                self.add_topic(topic, types[0])
            except (FileNotFoundError, ImportError, AttributeError) as err:
                # A type this environment has no definition of (another node's): skipped.
                self.get_logger().warning(f'not served: {topic} ({types[0]}): {err}')
                self._served[topic] = None

    def destroy_node(self) -> None:
        self.bridge.close()
        super().destroy_node()


def _message_class(type_name: str):
    from .recorder import message_class
    return message_class(type_name)


def main(args=None) -> None:
    """``ros2 run``-style entry point: ``foxglove_bridge --ros-args -p port:=8765``."""
    from leo_dynamics.nodes import spin_main
    spin_main(FoxgloveBridgeNode, args)


@contextlib.contextmanager
def bridge_process(domain_id: int, port: int = DEFAULT_PORT, host: str = '127.0.0.1', *,
                   localhost_only: bool = True, startup_s: float = 30.0, field='--foxglove'):
    """A :class:`FoxgloveBridgeNode` in a child process on ``domain_id`` (its own interpreter:
    forwarding costs the run no GIL time), discovering every topic; yields its ``ws://`` URL
    once the child says its server listens (another program's listener on the port would
    fool a connection test) and stops it (SIGINT) on leaving. A port that cannot be served is
    an :class:`InputError` on ``field`` with the child's one-line reason."""
    from .domains import ros_environment
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise InputError(field, f'got {port!r}; allowed range [1, 65535] (a TCP port)')
    env = dict(os.environ, **ros_environment(domain_id, localhost_only))
    command = [sys.executable, '-m', 'leo_bringup.foxglove_bridge', '--ros-args',
               '-p', f'port:={port}', '-p', f'host:={host}']
    with tempfile.TemporaryFile('w+') as errors:
        proc = subprocess.Popen(command, env=env, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=errors)
        try:
            reach = '127.0.0.1' if host in ('0.0.0.0', '') else host
            deadline = time.monotonic() + startup_s
            while True:
                errors.seek(0)
                said = errors.read()
                if LISTENING in said:
                    break
                if proc.poll() is not None:
                    lines = said.strip().splitlines() or [f'exit {proc.returncode}']
                    raise InputError(field, lines[-1].split(': ', 1)[-1])
                if time.monotonic() > deadline:
                    raise RuntimeError(f'the Foxglove bridge did not listen on port {port} '
                                       f'within {startup_s:g} s')
                time.sleep(0.05)
            yield f'ws://{reach}:{port}'
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


if __name__ == '__main__':
    main()
