"""One way of running the graph: every node in this process, one ``EventsExecutor``
(:func:`leo_bringup.runner.run` with ``processes=False``, the default).

The propagator, the guidance node (unless the controller is external), the science node and
the recorder share one executor spun in slices (:class:`~leo_bringup.runner._Slicer`); a
watchdog thread ends a run whose callback hangs; on a normal end, a failure, SIGINT or
SIGTERM the bag and the summary are finalised.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from pathlib import Path

from .cli import RunFailure
from .runner import (FINAL_COUNTS_TIMEOUT_S, SLICE_S, RunResult, _ExternalWait, _Signals,
                     _Slicer, _build_science, _parameters, bag_metadata, close_bag,
                     events_executor,
                     guidance_parameters, node_options, node_topics, outcome,
                     propagator_parameters, recording_plan, wait_for_final_counts,
                     wait_for_graph)
from .scenario import Scenario, external_controller


def run_in_process(scenario: Scenario, out: Path, domain_id: int, *, progress,
                   controller_timeout_s: float, max_dv_m_s, science: bool,
                   controller_object, namespace: str = '',
                   helpers: bool = False) -> RunResult:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from leo_dynamics.nodes.propagator import PropagatorNode
    from leo_guidance.nodes.guidance import GuidanceNode
    from .bag import LEO_METADATA, BagWriter
    from .bag_follower import BagFollower, add_followed_analysis
    from .recorder import RecorderNode

    bag_path = out / 'run.mcap'
    tmp_path = out / 'run.mcap.tmp'
    summary_path = out / 'summary.json'
    for stale in (bag_path, summary_path):
        stale.unlink(missing_ok=True)
    wall0 = time.monotonic()
    context = Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    common = {'context': context, 'start_parameter_services': False,
              **node_options(namespace)}
    writer = BagWriter(tmp_path)
    writer.set_metadata(LEO_METADATA, bag_metadata(scenario, namespace))
    nodes = []
    recorder = propagator = science_node = guidance = None
    executor = None
    status, error = 'failed', None
    watchdog = _Watchdog(controller_timeout_s)
    signals = _Signals()
    follower = None
    try:
        # The summary's bag analysis, on the other core as the bag is written.
        follower = BagFollower.start(tmp_path, scenario, namespace, helpers)
        from leo_dynamics.timescales import EpochClock
        epoch_ns = EpochClock(scenario.epoch).epoch_unix_ns
        prop_params = propagator_parameters(scenario, controller_timeout_s=controller_timeout_s,
                                            max_dv_m_s=max_dv_m_s)
        if controller_object is not None:   # its horizon topic carries its own name
            prop_params['controllers'] = [getattr(controller_object, 'name',
                                                  scenario.controller)]
        # The node builds its integrator from these parameters (initial states, force
        # model), as it does when started on its own.
        propagator = PropagatorNode(parameter_overrides=_parameters(prop_params), **common)
        nodes = [propagator]
        external = external_controller(scenario.controller)
        if external is None:       # an external controller is a node of its own
            guidance = GuidanceNode(
                controller_object,
                parameter_overrides=_parameters(guidance_parameters(scenario)), **common)
            nodes.append(guidance)
        if science:
            # With helpers, its science on the other core (leo_science.worker).
            science_node = _build_science(scenario, context, common, offload=helpers)
            nodes.append(science_node)
        topics = sorted({topic for node in nodes for topic in node_topics(node)})
        plan = recording_plan(scenario, {node.get_name(): node_topics(node) for node in nodes},
                              namespace)
        recorder = RecorderNode(writer, topics=topics, initial_time_ns=epoch_ns, **plan,
                                **common)
        executor = events_executor(context)
        for node in nodes + [recorder]:
            executor.add_node(node)
        with signals:
            wait_for_graph(executor, nodes, recorder, signals)
            if external is not None:
                wait = _ExternalWait(propagator, external, controller_timeout_s, domain_id)
                while signals.signum is None and not wait.ready():
                    executor.spin_once(timeout_sec=0.01)
                    if wait.timed_out():
                        raise RunFailure(wait.failure())
            if signals.signum is None:
                propagator.start()
                watchdog.start(propagator)
                total = propagator.end_s
                last_report = -math.inf
                # Spinning in slices keeps the event loop in C++ between checks of the
                # flags (a spin_once per event costs ~10 us of Python each). The executor
                # checks its timeout only when idle, so a steady timer ends each slice.
                slicer = _Slicer(recorder)
                signals.on_signal = slicer.end_slice
                while not propagator.finished and signals.signum is None:
                    executor.spin_until_future_complete(slicer.next_slice(),
                                                        timeout_sec=SLICE_S)
                    watchdog.beat()
                    if progress is not None and time.monotonic() - last_report > 0.2:
                        last_report = time.monotonic()
                        progress(propagator.t, total, last_report - wall0)
                if signals.signum is not None:
                    propagator.stop(f'interrupted by {signal.Signals(signals.signum).name}')
                _settle(executor, propagator, science_node, guidance, recorder,
                        FINAL_COUNTS_TIMEOUT_S if signals.signum is None else 2.0)
                if progress is not None:
                    progress(propagator.t, total, time.monotonic() - wall0)
        if signals.signum is not None:
            status, error = 'interrupted', f'interrupted by {signal.Signals(signals.signum).name}'
        elif propagator.failure is not None:
            status, error = 'failed', propagator.failure
        else:
            status = 'finished'
    except _Stuck as err:
        status, error = 'failed', str(err)
    except RunFailure as err:
        status, error = 'failed', str(err)
    except KeyboardInterrupt:
        status, error = 'interrupted', 'interrupted by SIGINT'
        signals.signum = signals.signum or signal.SIGINT
    except Exception as err:  # a node's callback raised: finalise, then report it
        status, error = 'failed', f'{type(err).__name__}: {err}'
    finally:
        # A second Ctrl-C must not cut finalising the bag and the summary short.
        with _Signals():
            watchdog.stop()
            bag_error = close_bag(recorder, writer, tmp_path, bag_path)
            if bag_error is not None:
                status, error = 'failed', bag_error
            science_summary = {}
            if science_node is not None and hasattr(science_node, 'summary'):
                with contextlib.suppress(Exception):
                    science_summary = science_node.summary()
            summary = {}
            if propagator is not None:
                from .summary import build_summary
                summary = build_summary(
                    scenario=scenario, days=scenario.duration_days, status=status, error=error,
                    bag_path=bag_path, applied=[a.as_record() for a in propagator.applied],
                    rejected=[r.as_record() for r in propagator.rejected],
                    science=science_summary, wall_s=time.monotonic() - wall0, sim_s=propagator.t,
                    message_counts=dict(writer.counts), domain_id=domain_id, processes=False,
                    controller_report=guidance.report() if guidance is not None else {})
                add_followed_analysis(summary, scenario, bag_path, follower,
                                      bag_ok=bag_error is None)
            elif follower is not None:
                follower.close()
            from .summary import write_summary
            write_summary(summary_path, summary)
            if executor is not None:
                executor.shutdown()
            for node in nodes + ([recorder] if recorder is not None else []):
                node.destroy_node()
            rclpy.try_shutdown(context=context)
    return outcome(RunResult(bag_path, summary_path, summary), status, error, signals.signum)


#: Least time [s] the end of a run spins for the recorder's last deliveries (see _settle).
FINAL_DELIVERY_S = 2.0


def _settle(executor, propagator, science_node, guidance, recorder, timeout_s: float) -> None:
    """At the end: let the science node take every sample, tell the science and guidance
    nodes the run is over, and spin until the recorder has every producer's final counts
    (``timeout_s`` at most; a shortfall is reported on stderr, the bag keeps what came)."""
    import sys
    began = time.monotonic()
    deadline = began + timeout_s
    if science_node is not None:
        while science_node.taken < propagator.samples_published \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        science_node.finish()
    if guidance is not None:
        # Its answer to the last sample may still be queued.
        while guidance.listening and guidance.answered_s < propagator.t \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        guidance.finish()
    # What is left is this process's own queued deliveries: at least FINAL_DELIVERY_S for
    # them, however long the science worker (a low-priority helper on a busy machine) took.
    if not wait_for_final_counts(lambda: executor.spin_once(timeout_sec=0.01), recorder,
                                 max(FINAL_DELIVERY_S, deadline - time.monotonic())):
        sys.stderr.write(f'leo sim: warning: the recorder is missing messages after '
                         f'{time.monotonic() - began:.1f} s: {recorder.missing()}\n')


class _Stuck(BaseException):
    """Raised in the main thread when a callback has not returned for too long.

    A BaseException (like KeyboardInterrupt) so that no ``except Exception`` of a node's
    callback swallows it on its way out of the executor.
    """


class _Watchdog:
    """Ends a run whose callbacks stop returning (a controller stuck inside ``plan``).

    The propagator's own timer catches a controller that stops answering; it cannot fire
    while another callback of the same executor never returns. This thread notices that the
    run loop has not come round for longer than the controller timeout and sends SIGUSR1 to
    the main thread, whose handler raises :class:`_Stuck` inside the stuck callback; the run
    then finalises the bag and reports the sim time at which it stuck.
    """

    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self.reason: str | None = None
        self._beat = time.monotonic()
        self._stop = threading.Event()
        self._thread = None
        self._propagator = None
        self._old_handler = None

    def start(self, propagator) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        self._propagator = propagator
        self._beat = time.monotonic()
        self._old_handler = signal.signal(signal.SIGUSR1, self._raise)
        main = threading.main_thread().ident
        self._thread = threading.Thread(target=self._watch, args=(main,),
                                        name='leo-run-watchdog', daemon=True)
        self._thread.start()

    def _raise(self, signum, frame):
        raise _Stuck(self.reason or 'a node callback did not return')

    def beat(self) -> None:
        self._beat = time.monotonic()

    def _watch(self, main_ident: int) -> None:
        while not self._stop.wait(0.2):
            stalled = time.monotonic() - self._beat
            if stalled > self.timeout_s:
                t = getattr(self._propagator, 't', float('nan'))
                self.reason = (f'controller timeout: a node callback has not returned for '
                               f'{stalled:.1f} s (limit {self.timeout_s:g} s) at t = {t:.3f} s '
                               f'(a controller stuck in plan()?)')
                signal.pthread_kill(main_ident, signal.SIGUSR1)
                return

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self._old_handler is not None:
            signal.signal(signal.SIGUSR1, self._old_handler)
            self._old_handler = None
