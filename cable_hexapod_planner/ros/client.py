"""
``cable-hexapod-plan``: ask a running planner node for a path (the ros2 CLI is not on PyPI).

    cable-hexapod-plan --goal FORM... [--start FORM...] [--service NAME] [--timeout S]
                       [--tolerance T] [--config FILE] [--wait S] [--json]

Poses take the forms of ``cable-hexapod-planner plan``: ``pose X Y Z QX QY QZ QW`` (sent as
given), ``tt PHI THETA SIGMA``, ``params A B ...`` or a query name such as ``q2``.  The last
three need the robot's constraint: by default it is read from the node's own parameters (so it
always matches the node), or from ``--config``.  Without ``--start`` the start is empty: the
node starts from the end of its last successful plan.

Prints the status, planning time, charts, cost and minimum tension margin (``--json``: the
path document of files.path_document with the poses and the status values).  Exit codes are
planning.status.ExitCode: 0 found, 1 not found (no path, budget, timeout, cancelled, busy,
trajectory rejected), 2 bad input (the arguments, or a request the node refused as such) or
no service, 3 no answer within ``--timeout`` (the plan is then cancelled).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, field
import math
import sys
import time
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.srv import GetPlan
import numpy as np
from rcl_interfaces.srv import GetParameters, ListParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.utilities import remove_ros_args
from std_srvs.srv import Trigger

from . import conversions as conv
from .interface import PLAN_SERVICE, SERVICE_QOS
from .parameters import GEOMETRY_PREFIXES
from ..cli.main import OneLineParser
from ..cli.pose_tokens import parse_waypoint
from ..files.params_file import load_config
from ..files.path_document import dumps, header, poses_field
from ..model.orientation import matrix_to_quaternion
from ..model.parameters import config_from_parameters, PlannerConfig
from ..model.pose_parameters import Pose, waypoint_pose
from ..planning.status import exit_code, ExitCode

#: a pose as (position [m], quaternion x y z w)
Pose6 = tuple[np.ndarray, np.ndarray]


@dataclass
class Pending:
    """A request sent and not yet collected: its stamp key, future and send time."""

    key: str
    future: Any
    sent: float
    answered: list[float] = field(default_factory=list)


@dataclass
class ClientResult:
    """What the node answered: the path and (when it arrived) the matching final status."""

    status: str
    message: str
    values: dict = field(default_factory=dict)
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    quaternions: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    seconds: float = float('nan')
    level: str = ''

    @property
    def found(self) -> bool:
        return self.status == 'found' and len(self.positions) > 0

    def number(self, key: str) -> float:
        """Return a numeric status value (NaN when absent)."""
        try:
            return float(self.values.get(key, 'nan'))
        except ValueError:
            return float('nan')

    def to_json(self) -> dict:
        """Return a path document (files.path_document) with what the node answered."""
        doc = header(self.status, self.message, self.number('cost'))
        doc.update(level=self.level, seconds=self.seconds, values=self.values,
                   poses=poses_field(self.positions, self.quaternions))
        return doc


class PlanClient:
    """
    A client of one planner node: ``~/plan_path``, ``~/cancel``, ``~/plan_status``, parameters.

    Owns a node and a single-threaded executor in ``context`` (default: the global one).
    """

    def __init__(self, service: str = PLAN_SERVICE, context: Any = None,
                 node_name: str = 'cable_hexapod_plan_client') -> None:
        self.service = service
        self.node_path = service.rsplit('/', 1)[0] or '/'
        self.node = rclpy.create_node(node_name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._plan = self.node.create_client(GetPlan, service, qos_profile=SERVICE_QOS)
        self._cancel = self.node.create_client(Trigger, f'{self.node_path}/cancel')
        self._statuses: dict[str, tuple[str, dict, str]] = {}
        self._last_stamp = 0
        self.status_topic = f'{self.node_path}/plan_status'
        self._sub = self.node.create_subscription(DiagnosticArray, self.status_topic,
                                                  self._on_status, 100)

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()

    # -- plumbing ------------------------------------------------------------------------------
    def _on_status(self, msg: DiagnosticArray) -> None:
        for entry in msg.status:
            values = conv.diagnostic_values(entry)
            if values.get('status') != 'planning' and 'request_stamp' in values:
                self._statuses[values['request_stamp']] = (entry.message, values,
                                                           conv.level_name(entry.level))

    def _spin_until(self, done, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, left))
        return True

    def _call(self, client: Any, request: Any, timeout: float) -> Any:
        future = client.call_async(request)
        if not self._spin_until(future.done, timeout):
            client.remove_pending_request(future)
            return None
        return future.result()

    def _stamp(self):
        now = self.node.get_clock().now().nanoseconds
        now = max(now, self._last_stamp + 1)
        self._last_stamp = now
        return Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000)

    # -- API -------------------------------------------------------------------------------------
    def wait_for_service(self, timeout: float) -> bool:
        """Wait until the plan service is there and the status topic is matched (True then)."""
        if not self._spin_until(self._plan.service_is_ready, timeout):
            return False
        self._spin_until(lambda: self._sub.get_publisher_count() > 0, min(timeout, 3.0))
        return True

    def parameters(self, timeout: float = 5.0) -> dict[str, Any] | None:
        """
        Return the node's parameters as a dict name -> value.

        None when its parameter services don't answer.
        """
        lister = self.node.create_client(ListParameters, f'{self.node_path}/list_parameters')
        getter = self.node.create_client(GetParameters, f'{self.node_path}/get_parameters')
        try:
            if not self._spin_until(lambda: (lister.service_is_ready()
                                             and getter.service_is_ready()),
                                    timeout):
                return None
            listed = self._call(lister, ListParameters.Request(), timeout)
            if listed is None:
                return None
            names = list(listed.result.names)
            got = self._call(getter, GetParameters.Request(names=names), timeout)
            if got is None:
                return None
            values = {n: conv.parameter_value_to_python(v) for n, v in zip(names, got.values)}
            return {n: v for n, v in values.items() if v is not None}
        finally:
            self.node.destroy_client(lister)
            self.node.destroy_client(getter)

    def remote_config(self, timeout: float = 5.0) -> tuple[PlannerConfig, str] | None:
        """Return the node's robot, constraint and queries, and its frame_id."""
        values = self.parameters(timeout)
        if values is None:
            return None
        model = {k: v for k, v in values.items()
                 if k.startswith(GEOMETRY_PREFIXES + ('queries.',))}
        return config_from_parameters(model), str(values.get('frame_id', 'base'))

    def cancel(self, timeout: float = 5.0) -> bool:
        """Ask the node to cancel its running plan; True if one was running."""
        if not self._spin_until(self._cancel.service_is_ready, timeout):
            return False
        response = self._call(self._cancel, Trigger.Request(), timeout)
        return bool(response and response.success)

    def plan(self, goal: Pose6, start: Pose6 | None, frame_id: str = 'base',
             tolerance: float = 0.0, timeout: float = 120.0,
             status_wait: float = 3.0) -> ClientResult | None:
        """
        Call the service; None on timeout (the caller may cancel).

        ``start`` None: empty start.
        """
        return self.plan_many([(goal, start)], frame_id, tolerance, timeout, status_wait)[0]

    def plan_many(self, queries: Sequence[tuple[Pose6, Pose6 | None]], frame_id: str = 'base',
                  tolerance: float = 0.0, timeout: float = 120.0,
                  status_wait: float = 3.0) -> list[ClientResult | None]:
        """
        Send every (goal, start) request at once, then collect the answers.

        None for a request not answered within ``timeout`` of the first being sent.
        """
        sent = [self.send(goal, start, frame_id, tolerance) for goal, start in queries]
        return self.collect(sent, timeout, status_wait)

    def send(self, goal: Pose6, start: Pose6 | None, frame_id: str = 'base',
             tolerance: float = 0.0) -> Pending:
        """Send one request without waiting (``start`` None: empty start)."""
        stamp = self._stamp()
        request = GetPlan.Request(tolerance=float(tolerance))
        request.goal = conv.pose_to_pose_stamped(goal[0], goal[1], frame_id, stamp)
        if start is not None:
            request.start = conv.pose_to_pose_stamped(start[0], start[1], frame_id, stamp)
        else:
            request.start.pose.orientation.w = 0.0
        pending = Pending(conv.stamp_to_str(stamp), self._plan.call_async(request),
                          time.monotonic())
        pending.future.add_done_callback(lambda _f: pending.answered.append(time.monotonic()))
        return pending

    def collect(self, sent: Sequence[Pending], timeout: float = 120.0,
                status_wait: float = 3.0) -> list[ClientResult | None]:
        """Wait for the answers and final statuses of sent requests (None: no answer)."""
        self._spin_until(lambda: all(p.future.done() for p in sent), timeout)
        keys = [p.key for p in sent if p.future.done()]
        self._spin_until(lambda: all(k in self._statuses for k in keys), status_wait)
        return [self._result(p) for p in sent]

    def spin(self, seconds: float) -> None:
        """Process callbacks for ``seconds`` (e.g. while a sent request runs)."""
        self._spin_until(lambda: False, seconds)

    def _result(self, pending: Pending) -> ClientResult | None:
        if not pending.future.done():
            self._plan.remove_pending_request(pending.future)
            return None
        positions, quaternions = conv.path_msg_to_arrays(pending.future.result().plan)
        if pending.key in self._statuses:
            message, values, level = self._statuses.pop(pending.key)
            status = values.get('status', 'unknown')
        else:
            message, values, level = 'no status received', {}, ''
            status = 'found' if len(positions) else 'unknown'
        answered = pending.answered[0] if pending.answered else time.monotonic()
        return ClientResult(status, message, values, positions, quaternions,
                            answered - pending.sent, level)


# -- command line ------------------------------------------------------------------------------
def pose_from_tokens(tokens: Sequence[str],
                     config: PlannerConfig | None) -> tuple[np.ndarray, np.ndarray]:
    """(position, quaternion) of a pose form; ``pose ...`` is sent as given (no config needed)."""
    waypoint = parse_waypoint(tokens, config.queries if config is not None else {})
    if isinstance(waypoint, Pose):
        return waypoint.position, waypoint.quaternion
    if config is None:
        raise ValueError("this pose form needs the robot's config (node parameters or --config)")
    position, rotation = waypoint_pose(config.constraint, waypoint)
    return np.asarray(position, float), matrix_to_quaternion(rotation)


def format_result(result: ClientResult) -> str:
    def num(key: str, fmt: str) -> str:
        value = result.number(key)
        return format(value, fmt) if math.isfinite(value) else '-'

    lines = [f'status: {result.status} ({result.message})',
             f"planning time: {num('planning_time', '.3f')} s, "
             f"charts: {result.values.get('charts', '-')}, "
             f"cost: {num('cost', '.4f')}, "
             f"min tension margin: {num('min_tension_margin', '.4f')} N"]
    if result.found:
        lines.append(f'path: {len(result.positions)} poses, '
                     f"trajectory {num('trajectory_duration', '.2f')} s "
                     f'(answer after {result.seconds:.2f} s)')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog='cable-hexapod-plan',
                           description=__doc__.strip().splitlines()[0])
    parser.add_argument('--goal', nargs='+', required=True, metavar='TOKEN',
                        help='goal pose: pose X Y Z QX QY QZ QW | tt PHI THETA SIGMA | params ... '
                             '| QUERY')
    parser.add_argument('--start', nargs='+', metavar='TOKEN',
                        help='start pose (same forms); default: empty, the end of the last plan')
    parser.add_argument('--service', default=PLAN_SERVICE,
                        help=f'plan service (default {PLAN_SERVICE})')
    parser.add_argument('--timeout', type=float, default=120.0,
                        help='seconds to wait for the answer')
    parser.add_argument('--wait', type=float, default=10.0, help='seconds to wait for the service')
    parser.add_argument('--tolerance', type=float, default=0.0,
                        help='goal tolerance (planner cost units)')
    parser.add_argument('--config', help='config YAML for query names and angle forms '
                        "(default: the node's own parameters)")
    parser.add_argument('--frame-id', help="frame of the poses (default: the node's frame_id)")
    parser.add_argument('--json', action='store_true', help='print one JSON object per answer')
    parser.add_argument('--repeat', type=int, default=1, metavar='N',
                        help='send N copies of the request at once (a burst: one is planned, '
                             'the others answered, busy if it still runs); exit 0 if any found')
    return parser


def run(args: argparse.Namespace) -> int:
    client = PlanClient(args.service)
    try:
        if not client.wait_for_service(args.wait):
            print(f'error: no service {args.service} within {args.wait:g} s', file=sys.stderr)
            return ExitCode.BAD_INPUT
        config, frame = None, 'base'
        if args.config:
            config = load_config(args.config)
        needs_config = any(t and t[0] != 'pose' for t in (args.goal, args.start or ['pose']))
        if needs_config or args.frame_id is None:
            remote = client.remote_config()
            if remote is not None:
                config = config or remote[0]
                frame = remote[1]
        frame = args.frame_id or frame
        try:
            goal = pose_from_tokens(args.goal, config)
            start = pose_from_tokens(args.start, config) if args.start else None
        except ValueError as exc:
            print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        results = client.plan_many([(goal, start)] * args.repeat, frame, args.tolerance,
                                   args.timeout)
        if any(r is None for r in results):
            client.cancel()
            print(f'error: no answer from {args.service} within {args.timeout:g} s '
                  '(plan cancelled)', file=sys.stderr)
            return ExitCode.NO_ANSWER
        for result in results:
            print(dumps(result.to_json(), indent=None) if args.json else format_result(result))
        return min((ExitCode.SUCCESS if r.found else exit_code(r.status) for r in results),
                   default=ExitCode.SUCCESS)
    finally:
        client.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Console script entry point; returns the exit code."""
    argv = list(sys.argv if argv is None else [sys.argv[0], *argv])
    args = build_parser().parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    try:
        return run(args)
    except KeyboardInterrupt:
        return 130
    except ValueError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    raise SystemExit(main())
