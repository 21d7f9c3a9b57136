"""Replaying a bag the way ``ros2 bag play`` does: every message republished as recorded, on
sim time, with ``/clock``.

Semantics (rosbag2 Jazzy's player, where it has the option):

- Order: messages are published in log-time order, ties in file order
  (:func:`leo_bringup.bag.iter_bag`), each when the playback time reaches its log time.
  Playback time runs at ``rate`` x wall time from the first played message
  (``start + start_offset``); a large rate (up to 1e9, the documented maximum) plays as fast
  as the subscribers take the messages. Nothing is ever skipped or reordered at any rate:
  publishers are reliable keep-all, and a publish that the middleware refuses because a
  subscriber lags is retried until it goes through (flow control,
  :func:`leo_dynamics.nodes.publish_held_back`; a subscriber that takes nothing for 60 s
  ends the play with an error). Each topic's messages reach a subscriber complete and in
  order; DDS keeps no order *between* topics, so a subscriber of several topics receives each
  stream in order but may interleave them differently.
- Selection: ``topics`` and ``regex`` (a Python regular expression that must match the whole
  topic name, as rosbag2's MCAP filter does) select the union of what they name (all topics
  when neither is given); ``exclude_topics`` and ``exclude_regex`` then remove topics.
  ``remap`` renames topics on publishing (``{'/a': '/b'}``).
- ``/clock`` is published whatever the selection (unless ``/clock`` is excluded): a bag that
  recorded it replays its own clock messages; one that did not gets a ``/clock`` at each
  message's log time. With ``clock_hz``, ``/clock`` is instead published at that wall-clock
  frequency with the current playback time (the bag's own clock messages are then not
  replayed). In every mode ``/clock`` is never behind a message: before a message logged
  later than the last ``/clock`` published, a ``/clock`` at its log time goes out first, and
  a generated ``/clock`` never goes back in time (within one loop).
- ``start_offset_s`` skips that much of the bag (bag seconds); ``delay_s`` waits that long
  (wall seconds) before each play; ``loop`` plays again from the start at the end.
- Pause / resume / step: ``start_paused``; the services ``/rosbag2_player/pause``,
  ``resume``, ``toggle_paused``, ``is_paused`` and ``play_next`` (``std_srvs/srv/Trigger``:
  rosbag2's names, its own interface package is not installable here); with ``keys``, on a
  terminal: space pauses and resumes, ``s`` or the right arrow plays the next message while
  paused. While paused, playback time stands still; ``play_next`` publishes the next message
  at once and moves playback time to its log time.
- Before the first message the player waits (at most ``wait_for_subscribers_s``) until every
  played topic has a subscriber, or until the subscribers it has found stop changing for
  1 s (a node that listens to a few topics only), so a node started just before is fed
  from the first message.
- QoS: reliability and durability as the recording's publishers offered them
  (``offered_qos_profiles``), history keep-all.

The timing logic is :class:`Timeline` (no ROS); :func:`play` binds it to rclpy.
"""

from __future__ import annotations

import os
import re
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import yaml

from leo_dynamics.validation import InputError, in_range

#: The largest ``rate`` (plays as fast as the subscribers take the messages).
MAX_RATE = 1e9
#: Default longest wait for subscribers before the first message [s].
SUBSCRIBER_WAIT_S = 3.0
#: Subscribers found and unchanged this long end the wait for the others [s].
SUBSCRIBERS_SETTLED_S = 1.0
#: Longest wait, at the end, for subscribers to acknowledge what was published [s].
ACK_WAIT_S = 5.0
#: Longest sleep of the playback loop, so that pause, stop and the clock react [s].
MAX_SLEEP_S = 0.02
#: Progress reports at most this often [s].
PROGRESS_PERIOD_S = 0.1
#: Name of the player node: its services are /rosbag2_player/pause etc., as rosbag2's.
NODE_NAME = 'rosbag2_player'
SERVICES = ('pause', 'resume', 'toggle_paused', 'is_paused', 'play_next')


class Timeline:
    """Playback time against wall time, with rate, pause and single steps (no ROS).

    Playback time [ns since the Unix epoch, bag time] advances by ``rate`` x the wall time
    elapsed while running and stands still while paused. Thread-safe: pause, resume and step
    come from service and keyboard threads while :meth:`wait` runs in the playing one.
    """

    def __init__(self, begin_ns: int, rate: float, *, paused: bool = False,
                 now: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self.rate = float(rate)
        self._now = now
        self._sleep = sleep
        self._lock = threading.Lock()
        self._paused = bool(paused)
        self._steps: list[threading.Event] = []
        self.restart(begin_ns)

    def restart(self, begin_ns: int) -> None:
        """Playback time = ``begin_ns`` now (a new loop)."""
        with self._lock:
            self._anchor_ns = int(begin_ns)
            self._anchor_wall = self._now()

    def _playback_locked(self) -> int:
        if self._paused:
            return self._anchor_ns
        return self._anchor_ns + int((self._now() - self._anchor_wall) * self.rate * 1e9)

    def playback_ns(self) -> int:
        """The current playback time [ns]."""
        with self._lock:
            return self._playback_locked()

    @property
    def paused(self) -> bool:
        return self._paused

    def pause(self) -> None:
        with self._lock:
            if not self._paused:
                self._anchor_ns = self._playback_locked()
                self._paused = True

    def resume(self) -> None:
        with self._lock:
            if self._paused:
                self._anchor_wall = self._now()
                self._paused = False

    def toggle(self) -> bool:
        """Pause if running, resume if paused; returns whether it is now paused."""
        if self._paused:
            self.resume()
        else:
            self.pause()
        return self._paused

    def request_step(self) -> threading.Event | None:
        """While paused: let the next message play now. Returns an event set once it has
        been handed to :meth:`wait`'s caller, or None when not paused (nothing to step)."""
        with self._lock:
            if not self._paused:
                return None
            done = threading.Event()
            self._steps.append(done)
            return done

    def wait(self, log_ns: int, *, stop: Callable[[], bool] = lambda: False,
             tick: Callable[[], None] = lambda: None) -> threading.Event | None | bool:
        """Block until the message logged at ``log_ns`` is due; False if ``stop()`` came
        first. Returns the step's event (to set once the message is out) when a step let it
        through, else True. ``tick()`` is called while waiting (the clock, progress)."""
        while True:
            if stop():
                return False
            with self._lock:
                if self._paused:
                    if self._steps:
                        self._anchor_ns = max(self._anchor_ns, int(log_ns))
                        return self._steps.pop(0)
                    remaining = None
                else:
                    remaining = (log_ns - self._playback_locked()) / 1e9 / self.rate
            if remaining is not None and remaining <= 0:
                return True
            tick()
            self._sleep(MAX_SLEEP_S if remaining is None else min(remaining, MAX_SLEEP_S))


@dataclass(frozen=True)
class Progress:
    """What the progress line shows (rosbag2's ``[RUNNING] Bag Time ... Duration ...``)."""

    paused: bool
    bag_time_ns: int      # current playback time
    elapsed_s: float      # bag seconds played since the start of this loop's play
    duration_s: float     # bag seconds this play covers
    published: int


def format_progress(p: Progress) -> str:
    """``[RUNNING]  Bag Time: 946684800.500000000  Duration: 0.500/10.000``."""
    sec, nsec = divmod(p.bag_time_ns, 1_000_000_000)
    state = '[PAUSED ]' if p.paused else '[RUNNING]'
    return (f'{state}  Bag Time: {sec}.{nsec:09d}  Duration: {p.elapsed_s:.3f}/'
            f'{p.duration_s:.3f}  Messages: {p.published}')


def _offered_qos(metadata_yaml: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    try:
        profiles = yaml.safe_load(metadata_yaml) or []
    except yaml.YAMLError:
        profiles = []
    if isinstance(profiles, list) and profiles:
        if all(isinstance(p, dict) and p.get('durability') == 'transient_local'
               for p in profiles):
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        if any(isinstance(p, dict) and p.get('reliability') == 'best_effort'
               for p in profiles):
            reliability = ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=reliability,
                      durability=durability)


def _compile(field: str, pattern: str | None):
    if pattern is None:
        return None
    try:
        return re.compile(pattern)
    except re.error as err:
        raise InputError(field, f'{pattern!r} is not a regular expression ({err})') from None


def select_topics(names: Sequence[str], *, topics=None, regex=None, exclude_topics=None,
                  exclude_regex=None) -> list[str]:
    """The topics a play publishes (rosbag2's filter: ``topics`` and ``regex`` select their
    union, all when neither is given; the exclusions then remove topics; a regex must match
    the whole name). Names not in the bag are errors."""
    known = list(names)
    for field, listed in (('topics', topics), ('exclude_topics', exclude_topics)):
        for topic in listed or ():
            if topic not in known:
                raise InputError(field, f'{topic!r} is not in the bag; topics: '
                                        f'{", ".join(sorted(known))}')
    include = _compile('regex', regex)
    exclude = _compile('exclude_regex', exclude_regex)
    if topics is None and include is None:
        chosen = list(known)
    else:
        chosen = [t for t in known if (topics is not None and t in topics)
                  or (include is not None and include.fullmatch(t))]
    chosen = [t for t in chosen if t not in (exclude_topics or ())
              and not (exclude is not None and exclude.fullmatch(t))]
    return chosen


def parse_remaps(remaps) -> dict[str, str]:
    """``['/a:=/b', ...]`` (or a mapping) -> ``{'/a': '/b'}``."""
    if remaps is None:
        return {}
    if isinstance(remaps, dict):
        items = list(remaps.items())
    else:
        items = []
        for text in remaps:
            old, sep, new = str(text).partition(':=')
            if not sep or not old or not new:
                raise InputError('remap', f'got {text!r}; allowed: OLD:=NEW topic names')
            items.append((old, new))
    out = {}
    for old, new in items:
        for name in (old, new):
            if not re.fullmatch(r'/?[A-Za-z_~{][A-Za-z0-9_/{}~]*', name) or '//' in name:
                raise InputError('remap', f'{name!r} is not a ROS topic name')
        out['/' + old.lstrip('/')] = '/' + new.lstrip('/')
    return out


class _Keys:
    """Space: pause / resume; ``s`` or the right arrow: next message (a terminal only)."""

    def __init__(self, timeline: Timeline, stream=None):
        self.timeline = timeline
        self.stream = stream if stream is not None else sys.stdin
        self._stop = threading.Event()
        self._thread = None
        self._saved = None

    def start(self) -> bool:
        try:
            if not self.stream.isatty():
                return False
            import termios
            import tty
            fd = self.stream.fileno()
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)
        except (OSError, ValueError, AttributeError, ImportError):
            return False
        self._thread = threading.Thread(target=self._run, args=(fd,), daemon=True)
        self._thread.start()
        return True

    def handle(self, key: bytes) -> None:
        if key == b' ':
            self.timeline.toggle()
        elif key in (b's', b'S', b'\x1b[C'):
            self.timeline.request_step()

    def _run(self, fd: int) -> None:
        import select
        while not self._stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if ready:
                try:
                    key = os.read(fd, 3)
                except OSError:
                    return
                self.handle(key)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1)
        if self._saved is not None:
            import termios
            try:
                termios.tcsetattr(self.stream.fileno(), termios.TCSADRAIN, self._saved)
            except (OSError, ValueError):
                pass


def _services(node, timeline: Timeline) -> list:
    """rosbag2's playback-control services under the player node, as std_srvs Trigger."""
    from std_srvs.srv import Trigger

    def answer(response, success, message=''):
        response.success = bool(success)
        response.message = message
        return response

    def pause(_request, response):
        timeline.pause()
        return answer(response, True, 'paused')

    def resume(_request, response):
        timeline.resume()
        return answer(response, True, 'running')

    def toggle(_request, response):
        return answer(response, True, 'paused' if timeline.toggle() else 'running')

    def is_paused(_request, response):
        return answer(response, timeline.paused, 'paused' if timeline.paused else 'running')

    def play_next(_request, response):
        done = timeline.request_step()
        if done is None:
            return answer(response, False, 'not paused: play_next steps a paused player')
        # rosbag2 answers once the message is out (bounded here: the end of the bag never
        # plays it).
        played = done.wait(timeout=2.0)
        return answer(response, played, 'played the next message' if played else
                      'no message played (the end of the bag?)')

    handlers = {'pause': pause, 'resume': resume, 'toggle_paused': toggle,
                'is_paused': is_paused, 'play_next': play_next}
    return [node.create_service(Trigger, f'~/{name}', handlers[name]) for name in SERVICES]


def _publish(publisher, data: bytes) -> None:
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from leo_dynamics.nodes import publish_held_back
    try:
        publisher.publish(data)
    except _rclpy.RCLError:     # a subscriber lags: hold the play back until it has room
        try:
            publish_held_back(publisher, data)
        except _rclpy.RCLError as err:
            from .cli import RunFailure
            raise RunFailure(f'{publisher.topic_name}: a subscriber has taken nothing for '
                             f'60 s (a stopped node?): {err}') from None


def _wait_for_subscribers(publishers: list, limit_s: float, stop: Callable[[], bool]) -> None:
    if limit_s <= 0 or not publishers:
        return
    began = time.monotonic()
    last, since = None, began
    while time.monotonic() - began < limit_s and not stop():
        counts = tuple(p.get_subscription_count() for p in publishers)
        if all(counts):
            return
        if counts != last:
            last, since = counts, time.monotonic()
        elif any(counts) and time.monotonic() - since >= SUBSCRIBERS_SETTLED_S:
            return
        time.sleep(0.01)


def resolve_domain(domain_id):
    """The domain a play uses: ``domain_id``, else ``ROS_DOMAIN_ID``, else 0 (checked)."""
    from .domains import check_domain_id
    if domain_id is None:
        text = os.environ.get('ROS_DOMAIN_ID', '') or '0'
        try:
            domain_id = int(text)
        except ValueError:
            raise InputError('ROS_DOMAIN_ID', f'got {text!r} in the environment; allowed '
                                              f'range [0, 232]') from None
        check_domain_id('ROS_DOMAIN_ID', domain_id)
    else:
        check_domain_id('domain_id', domain_id)
    return domain_id


def play(bag, *, rate: float = 1.0, topics: Sequence[str] | None = None,
         regex: str | None = None, exclude_topics: Sequence[str] | None = None,
         exclude_regex: str | None = None, start_offset_s: float = 0.0, delay_s: float = 0.0,
         loop: bool = False, remap=None, clock_hz: float | None = None,
         start_paused: bool = False, domain_id: int | None = None, context=None,
         wait_for_subscribers_s: float = SUBSCRIBER_WAIT_S, keys: bool = False,
         max_loops: int | None = None,
         should_stop: Callable[[], bool] | None = None,
         on_start: Callable[[float], None] | None = None,
         on_warning: Callable[[str], None] | None = None,
         on_progress: Callable[[Progress], None] | None = None,
         on_publish: Callable[[str, int, bool], None] | None = None,
         timeline_ready: Callable[[Timeline], None] | None = None) -> int:
    """Publish a bag's messages (module docstring for the semantics); returns how many of
    the bag's messages were published (generated ``/clock`` messages not counted).

    Parameters
    ----------
    bag : path
        The ``.mcap`` file (or a directory holding one); a killed writer's or truncated file
        is played up to its damage (``on_warning`` says so).
    rate : float
        Playback speed relative to the recording, (0, 1e9].
    topics, regex, exclude_topics, exclude_regex
        The selection (:func:`select_topics`).
    start_offset_s : float
        Bag seconds skipped at the start, [0, duration].
    delay_s : float
        Wall seconds waited before each play, [0, 3600].
    loop : bool
        Play again from the start at the end (until stopped, or ``max_loops`` plays).
    remap : sequence of 'OLD:=NEW' or dict, optional
        Topic renames on publishing.
    clock_hz : float, optional
        Publish ``/clock`` at this wall-clock frequency [Hz] with the playback time,
        (0, 1e4]; default: the bag's own ``/clock`` (or one per message).
    start_paused : bool
        Start paused (resume or step with the services or keys).
    domain_id : int, optional
        DDS domain (default: ``ROS_DOMAIN_ID`` or 0). Ignored when ``context`` is given.
    context : rclpy.context.Context, optional
        An initialised context to publish in (tests); otherwise one is created.
    wait_for_subscribers_s : float
        Longest wait for subscribers before the first message [s], [0, 3600] (0: none).
    keys : bool
        Keyboard control when stdin is a terminal.
    should_stop : callable, optional
        Polled while playing; playback ends when it returns True.
    on_start : callable, optional
        ``on_start(span_s)`` once the options are checked, before anything is published.
    on_warning : callable, optional
        ``on_warning(text)`` for an incomplete or damaged bag.
    on_progress : callable, optional
        ``on_progress(Progress)`` at most every 0.1 s, and once at the end.
    on_publish : callable, optional
        ``on_publish(topic, time_ns, from_bag)`` after each publish (``/clock`` included;
        ``from_bag`` False for a generated one), in publishing order.
    timeline_ready : callable, optional
        ``timeline_ready(Timeline)`` before the first message (tests pause and step it).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from leo_dynamics.nodes import CLOCK_TOPIC, GRAPH_QOS, clock_cdr
    from .bag import bag_info, check_ros2_bag, iter_bag
    from .recorder import clock_ns_from_cdr, message_class

    rate = in_range('rate', rate, 0.0, MAX_RATE, low_open=True)
    delay_s = in_range('delay_s', delay_s, 0.0, 3600.0, unit='s')
    wait_for_subscribers_s = in_range('wait_for_subscribers_s', wait_for_subscribers_s, 0.0,
                                      3600.0, unit='s')
    if clock_hz is not None:
        clock_hz = in_range('clock_hz', clock_hz, 0.0, 1e4, low_open=True, unit='Hz')
    if context is None:
        domain_id = resolve_domain(domain_id)
    info = bag_info(bag)
    check_ros2_bag(info, info.path)
    names = {t.name: t for t in info.topics}
    clock_name = CLOCK_TOPIC
    if clock_name not in names:
        # A namespaced run's sim time is /<ns>/clock (its nodes' /clock is remapped there):
        # played, or generated, on that name.
        from leo_dynamics.nodes import clock_topic
        from .namespaces import bag_namespace
        clock_name = clock_topic(bag_namespace(info.path, list(names)))
    selected = select_topics(list(names), topics=topics, regex=regex,
                             exclude_topics=exclude_topics, exclude_regex=exclude_regex)
    remaps = parse_remaps(remap)
    for old in remaps:
        if old not in names:
            raise InputError('remap', f'{old!r} is not in the bag; topics: '
                                      f'{", ".join(sorted(names))}')
    start_offset_s = in_range('start_offset_s', start_offset_s, 0.0, info.duration_s,
                              unit='s')
    if clock_name in (exclude_topics or ()) or (
            exclude_regex is not None and re.fullmatch(exclude_regex, clock_name)):
        clock_mode = 'off'
    elif clock_hz is not None:
        clock_mode = 'hz'
    elif clock_name in names:
        clock_mode = 'bag'
    else:
        clock_mode = 'message'
    played_topics = [t for t in selected if t != clock_name or clock_mode == 'bag']
    if clock_mode == 'bag' and clock_name not in played_topics:
        played_topics.append(clock_name)     # /clock whatever the selection
    if not played_topics and clock_mode != 'hz':
        raise InputError('topics', 'the selection leaves no topic to play')
    span_s = info.duration_s - start_offset_s
    if not info.complete and on_warning is not None:
        on_warning(f'{info.path} is incomplete (no summary: its writer was killed or the file '
                   f'is truncated){f", it {info.damage}" if info.damage else ""}; playing the '
                   f'{info.message_count} complete messages before the damage')
    if on_start is not None:
        on_start(span_s)
    own_context = context is None
    if own_context:
        context = Context()
        rclpy.init(context=context, domain_id=domain_id)
    node = Node(NODE_NAME, context=context, start_parameter_services=False)
    first = info.start_ns if info.start_ns is not None else 0
    begin = first + int(round(start_offset_s * 1e9))
    timeline = Timeline(begin, rate, paused=start_paused)
    _services(node, timeline)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    done = threading.Event()

    def spin():
        while not done.is_set() and context.ok():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, name='player-services', daemon=True)
    spinner.start()
    keyboard = _Keys(timeline) if keys else None
    published = 0
    stop = should_stop or (lambda: False)
    try:
        if keyboard is not None:
            keyboard.start()
        publishers = {}
        for topic in played_topics:
            if topic == clock_name:
                continue
            t = names[topic]
            publishers[topic] = node.create_publisher(
                message_class(t.type), remaps.get(topic, topic),
                _offered_qos(t.offered_qos_profiles))
        clock_pub = None
        if clock_mode != 'off':
            from rosgraph_msgs.msg import Clock
            clock_pub = node.create_publisher(Clock, remaps.get(clock_name, clock_name),
                                              GRAPH_QOS)
        _wait_for_subscribers(list(publishers.values()) + ([clock_pub] if clock_pub else []),
                              wait_for_subscribers_s, stop)
        if timeline_ready is not None:
            timeline_ready(timeline)
        # 'cap': the log time of the message being waited for (then of the last one out):
        # the generated /clock and the progress line show the playback time up to it, so a
        # fast rate does not run them past the bag.
        state = {'clock': None, 'clock_wall': 0.0, 'progress_wall': 0.0, 'cap': begin}
        clock_period = 1.0 / clock_hz if clock_hz else None
        report = on_publish or (lambda topic, ns, from_bag: None)

        def send_clock(ns: int) -> None:
            _publish(clock_pub, clock_cdr(ns))
            state['clock'] = ns
            report(clock_name, ns, False)

        def progress(force: bool = False) -> None:
            now = time.monotonic()
            if on_progress is None or (not force and
                                       now - state['progress_wall'] < PROGRESS_PERIOD_S):
                return
            state['progress_wall'] = now
            ns = min(timeline.playback_ns(), state['cap'])
            on_progress(Progress(timeline.paused, ns, max(0.0, (ns - begin) / 1e9), span_s,
                                 published))

        def tick() -> None:
            if clock_period is not None and not timeline.paused:
                now = time.monotonic()
                if now - state['clock_wall'] >= clock_period:
                    state['clock_wall'] = now
                    ns = min(timeline.playback_ns(), state['cap'])
                    if state['clock'] is None or ns > state['clock']:
                        send_clock(ns)
            progress()

        warned = set()

        def warn(text: str) -> None:
            if text not in warned and on_warning is not None:
                warned.add(text)
                on_warning(text)

        plays = 0
        while True:
            if delay_s > 0:
                until = time.monotonic() + delay_s
                while time.monotonic() < until and not stop():
                    time.sleep(min(MAX_SLEEP_S, max(0.0, until - time.monotonic())))
            timeline.restart(begin)
            state['clock'] = None
            for _schema, channel, message in iter_bag(info.path, played_topics,
                                                      start_ns=begin, on_warning=warn,
                                                      warn_incomplete=False):
                log_ns = message.log_time
                state['cap'] = log_ns
                step = timeline.wait(log_ns, stop=stop, tick=tick)
                if step is False:
                    return published
                if channel.topic == clock_name:
                    _publish(clock_pub, message.data)
                    value = clock_ns_from_cdr(message.data)
                    state['clock'] = value if state['clock'] is None else max(state['clock'],
                                                                              value)
                    report(clock_name, value, True)
                else:
                    if clock_pub is not None and (state['clock'] is None
                                                  or state['clock'] < log_ns):
                        send_clock(log_ns)
                    _publish(publishers[channel.topic], message.data)
                    report(remaps.get(channel.topic, channel.topic), log_ns, True)
                published += 1
                if isinstance(step, threading.Event):
                    step.set()
                tick()
            plays += 1
            if not loop or (max_loops is not None and plays >= max_loops) or stop():
                break
        progress(force=True)
        # Hand every message over before the publishers go away: 5 s in all (a stopped
        # subscriber never acknowledges; 5 s per topic would be minutes for a whole bag).
        from rclpy.duration import Duration
        deadline = time.monotonic() + ACK_WAIT_S
        for pub in list(publishers.values()) + ([clock_pub] if clock_pub else []):
            left = max(0.0, deadline - time.monotonic())
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        return published
    finally:
        if keyboard is not None:
            keyboard.stop()
        done.set()
        spinner.join(timeout=2)
        executor.shutdown(timeout_sec=1)
        node.destroy_node()
        if own_context:
            rclpy.try_shutdown(context=context)
