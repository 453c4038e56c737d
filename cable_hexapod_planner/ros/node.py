"""The ROS 2 node: a plan-path service backed by the continuation planner, winch trajectories,
planner status, cancel and rerun output.  Wiring only: the planning core knows nothing of ROS,
message conversions live in :mod:`.ros_conversions`, timing and the safety check in
:mod:`.trajectory`, drawing in :mod:`.visualization`.

Start::

    cable-hexapod-planner-node --ros-args --params-file config/robot2_sphere.yaml \
        [-p name:=value ...] [-r __ns:=/rig1]

Without a params file the node runs the shipped default config (robot2_sphere.yaml); single
``-p`` values adjust it.  Overrides that define a robot of their own (``robot.base_anchors`` or
``robot.platform_anchors``) must give every geometry value: nothing is mixed in from the default
robot.

Interface (names relative to the node; ``~`` is ``<namespace>/cable_hexapod_planner``)

``~/plan_path`` (nav_msgs/srv/GetPlan)
    ``start`` and ``goal`` are PoseStamped in ``frame_id`` (the base frame; position [m],
    quaternion x y z w of unit norm).  An *empty start* -- ``header.frame_id == ""``, position 0
    and a zero or identity quaternion, e.g. a default-constructed PoseStamped -- means "start
    from the end of the last successful plan" (status ``no_previous_goal`` if there is none, or
    after a geometry change).  ``tolerance`` is the goal tolerance in the units of the planner's
    cost (m of great circle on the sphere, rad of rotation on a slice; 0 = reach the goal).
    The response is the verified path (nav_msgs/Path, the poses of the published trajectory);
    an empty path means failure, and ``~/plan_status`` says why.  One plan runs at a time: a
    request during a running plan is refused at once with status ``busy``.
``~/cancel`` (std_srvs/srv/Trigger)
    Stops the running plan (it ends with status ``cancelled``); success false if none runs.
``~/plan_status`` (diagnostic_msgs/DiagnosticArray)
    One final status per request: level (OK found; WARN cancelled, busy, timeout,
    budget_exceeded; ERROR otherwise), name (``<node>: plan_path``), message, hardware_id (the
    robot's name), and values ``status`` (the error code:
    a PlanStatus value -- found, no_path, budget_exceeded, timeout, cancelled,
    start_infeasible, goal_infeasible, start_off_constraint, goal_off_constraint,
    invalid_request, verification_failed -- or busy, wrong_frame, no_previous_goal,
    trajectory_rejected, internal_error), ``planning_time`` [s], ``charts`` (created by this
    request), ``cost`` (the planner's metric), ``min_tension_margin`` [N]; also
    ``charts_expanded``, ``charts_total``, ``strategy``, ``samples``, ``trajectory_points``,
    ``trajectory_duration`` [s], ``peak_speed``, ``peak_acceleration`` and ``request_stamp``
    (the goal's header.stamp, echoed so that a caller finds its own answer).  While planning:
    progress statuses (level OK) with ``status`` = planning, ``charts``, ``distance_to_goal``
    and ``elapsed``.
``~/path`` (nav_msgs/Path, reliable, transient local, depth 1): the last successful plan.
``winch_controller/joint_trajectory`` (trajectory_msgs/JointTrajectory)
    After a successful plan (``trajectory.publish``): joint_names the six winches,
    positions the cable lengths [m], velocities [m/s] (0 at the last point), time_from_start
    strictly increasing from ``trajectory.start_time`` > 0 (the first point is the start pose),
    header.stamp 0; no cable exceeds ``trajectory.max_speed`` or ``max_acceleration``.
``winch_controller/commands`` (std_msgs/Float64MultiArray)
    With ``trajectory.stream_rate`` > 0 Hz: the six lengths [m] sampled along the trajectory.

Safety: before anything is published the timed trajectory is checked independently
(:func:`.trajectory.check_trajectory`); a failure publishes nothing and reports
``trajectory_rejected`` with the reason.

Parameters: the flat names of a config file (robot.*, limits.*, wrench.*, constraint.*,
queries.*, planner.*; see :mod:`.config` and :class:`.planner.PlannerSettings`) plus
``frame_id``, ``trajectory.{joint_names, max_speed, max_acceleration, start_time, publish,
stream_rate}`` and ``rerun.{mode, path, url}``.  Each is validated by a callback registered
before declaring, so a bad file fails at start with the reason; at runtime a rejected change
returns the reason.  Planner settings may change at runtime; a change of geometry (robot,
limits, wrench, constraint) rebuilds the model and drops the kept atlas and the last goal.
Changes made while a plan runs are applied when it ends.  ``trajectory.joint_names`` and
``rerun.*`` are read-only.
"""

from __future__ import annotations

import math
import sys
import threading
import time
import traceback
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterUninitializedException)
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from . import conversions as conv
from ..model.parameters import config_from_parameters
from ..planning.planner import Planner, PlannerSettings
from ..planning.trajectory import check_trajectory, time_cable_path
from .parameters import (GEOMETRY_PREFIXES, ParameterError, Spec,
                              _GEOMETRY_SPECS, _NODE_SPECS, _NUMBERS, _PLANNER_DESCRIPTIONS,
                              _default_values, _freeze, check_parameter, check_parameters,
                              model_values, planner_values)

NODE_NAME = 'cable_hexapod_planner'
EXECUTOR_THREADS = 8

@dataclass(frozen=True)
class NodeSettings:
    """The node's own parameters, read once per request."""

    frame_id: str
    joint_names: tuple[str, ...]
    max_speed: float
    max_acceleration: float
    start_time: float
    publish: bool
    stream_rate: float


@dataclass
class Outcome:
    """What one request ends with."""

    status: str
    message: str
    values: dict
    path: Path


class CableHexapodPlannerNode(Node):
    """The planner node (see the module docstring for its interface)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._state_lock = threading.Lock()     # guards planner/config swaps and _pending_apply
        self._plan_lock = threading.Lock()      # held while a plan runs: one at a time
        self._cancel = threading.Event()
        self._planning = threading.Event()      # set while the planner runs (what cancel stops)
        self._pending_apply = False
        self._ready = False
        self._planner: Planner | None = None
        self._config = None
        self._geometry_key: Any = None
        self._planner_key: Any = None
        self._settings: NodeSettings | None = None
        self._last_goal: tuple[np.ndarray, np.ndarray] | None = None
        self._stream: tuple[Any, float] | None = None
        self._stream_timer = None
        self._stream_period = 0.0
        self._viz = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._declare_parameters()
        reason = check_parameters(self._values())
        if reason:
            raise ParameterError(reason)
        self._create_interfaces()
        self._ready = True
        self._apply_parameters()
        self.get_logger().info(
            f"planning for {self._config.robot.name} on {self.get_parameter('constraint.type').value}: "
            f'service {self._plan_service.service_name}')

    # -- parameters --------------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        overrides = set(self._parameter_overrides)
        defaults = _default_values()
        if {'robot.base_anchors', 'robot.platform_anchors'} & overrides:
            # a robot of their own: every geometry value must come from the overrides
            defaults = {k: v for k, v in defaults.items()
                        if not k.startswith(GEOMETRY_PREFIXES + ('queries.',))}
        if {'wrench.matrix', 'wrench.matrix_diagonal'} & overrides:
            defaults.pop('wrench.matrix', None)
            defaults.pop('wrench.matrix_diagonal', None)
        if any(n.startswith('queries.') for n in overrides) or 'constraint.type' in overrides:
            defaults = {k: v for k, v in defaults.items() if not k.startswith('queries.')}
        specs = dict(_GEOMETRY_SPECS)
        planner_defaults = {f.name: getattr(PlannerSettings(), f.name) for f in fields(PlannerSettings)}
        for key, value in planner_defaults.items():
            text, units, constraints = _PLANNER_DESCRIPTIONS.get(key, (key, '', ''))
            specs[f'planner.{key}'] = Spec(value, text, units, constraints)
        specs.update(_NODE_SPECS)
        names = set(defaults) | {n for n in overrides if n.startswith('queries.')}
        for name in sorted(n for n in names if n.startswith('queries.')):
            specs[name] = Spec(_NUMBERS, 'named query pose: constraint parameters', '',
                               'finite numbers, as many as the constraint has parameters',
                               dynamic=True)
        for name, spec in specs.items():
            default = spec.default
            if name in defaults and not name.startswith('planner.'):
                default = defaults[name]
            elif name.startswith('planner.') and name in defaults:
                default = type(spec.default)(defaults[name]) if not isinstance(spec.default, str) \
                    else defaults[name]
            self._declare(name, default, spec)
        unknown = sorted(n for n in overrides
                         if not self.has_parameter(n) and not n.startswith('qos_overrides.'))
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(unknown)}")

    def _declare(self, name: str, default: Any, spec: Spec) -> None:
        text = f'{spec.description} [{spec.units}]' if spec.units else spec.description
        descriptor = ParameterDescriptor(description=text, additional_constraints=spec.constraints,
                                         read_only=spec.read_only, dynamic_typing=spec.dynamic)
        self.declare_parameter(name, default, descriptor)

    def _values(self) -> dict[str, Any]:
        """All set parameters of this node (unset ones left out), arrays as lists."""
        values = {}
        for name in self._parameters:
            try:
                value = self.get_parameter(name).value
            except ParameterUninitializedException:
                continue
            if value is None:
                continue
            values[name] = list(value) if not isinstance(value, (str, bool, int, float)) else value
        return values

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validation: each value alone; once declared, the whole set with the changes."""
        for p in params:
            if p.type_ == Parameter.Type.NOT_SET:
                continue
            reason = check_parameter(p.name, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        if self._ready:
            values = self._values()
            for p in params:
                if p.type_ == Parameter.Type.NOT_SET:
                    values.pop(p.name, None)        # unset (dynamically typed parameters)
                else:
                    values[p.name] = p.value
            reason = check_parameters(values)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        if not self._ready:
            return
        with self._state_lock:
            if self._plan_lock.acquire(blocking=False):
                try:
                    self._apply_parameters()
                except Exception:  # noqa: BLE001 - validated before; never stop the executor
                    self.get_logger().error('applying parameters failed:\n' + traceback.format_exc())
                finally:
                    self._plan_lock.release()
            else:
                self._pending_apply = True      # applied when the running plan ends

    def _apply_parameters(self) -> None:
        """Make the planner, model and node settings match the parameters (plan not running)."""
        values = self._values()
        geometry = {k: _freeze(v) for k, v in values.items() if k.startswith(GEOMETRY_PREFIXES)}
        planner = planner_values(values)
        config = config_from_parameters(model_values(values))
        settings = PlannerSettings.from_mapping(planner)
        if self._planner is None or geometry != self._geometry_key:
            if self._planner is not None:
                self.get_logger().info('geometry changed: model rebuilt, atlas dropped')
            self._planner = Planner(config.robot, config.constraint, settings)
            self._last_goal = None
            if self._viz is not None:
                self._viz.log_robot(config.robot, config.constraint)
        elif planner != self._planner_key:
            self._planner.update_settings(settings)
        self._config, self._geometry_key, self._planner_key = config, geometry, planner
        self._settings = NodeSettings(
            frame_id=values['frame_id'], joint_names=tuple(values['trajectory.joint_names']),
            max_speed=values['trajectory.max_speed'],
            max_acceleration=values['trajectory.max_acceleration'],
            start_time=values['trajectory.start_time'], publish=values['trajectory.publish'],
            stream_rate=values['trajectory.stream_rate'])
        self._configure_stream(self._settings.stream_rate)

    # -- ROS interfaces ----------------------------------------------------------------------
    def _create_interfaces(self) -> None:
        self._plan_group = ReentrantCallbackGroup()       # so a second request can be refused
        self._control_group = MutuallyExclusiveCallbackGroup()
        self._stream_group = MutuallyExclusiveCallbackGroup()
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._status_pub = self.create_publisher(DiagnosticArray, '~/plan_status', 100)
        self._path_pub = self.create_publisher(Path, '~/path', latched)
        self._trajectory_pub = self.create_publisher(JointTrajectory,
                                                     'winch_controller/joint_trajectory', 10)
        self._commands_pub = self.create_publisher(Float64MultiArray, 'winch_controller/commands', 10)
        self._plan_service = self.create_service(GetPlan, '~/plan_path', self._on_plan_path,
                                                 callback_group=self._plan_group)
        self._cancel_service = self.create_service(Trigger, '~/cancel', self._on_cancel,
                                                   callback_group=self._control_group)
        values = self._values()
        self._status_name = f'{self.get_fully_qualified_name()}: plan_path'
        if values['rerun.mode'] != 'off':
            from ..viz.rerun_recording import Visualizer  # the only rerun user: imported when used

            self._viz = Visualizer.create(values['rerun.mode'], values['rerun.path'],
                                          values['rerun.url'])
        self.context.on_shutdown(self._cancel.set)

    def _configure_stream(self, rate: float) -> None:
        period = 1.0 / rate if rate > 0 else 0.0
        if period == self._stream_period:
            return
        if self._stream_timer is not None:
            self.destroy_timer(self._stream_timer)
            self._stream_timer = None
        if period > 0:
            self._stream_timer = self.create_timer(period, self._on_stream_timer,
                                                   callback_group=self._stream_group)
        self._stream_period = period

    # -- callbacks ---------------------------------------------------------------------------
    def _on_plan_path(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        try:
            response.plan = self._serve(request)
        except Exception:  # noqa: BLE001 - an exception here would stop the executor
            self.get_logger().error('plan_path failed:\n' + traceback.format_exc())
        return response

    def _on_cancel(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        running = self._planning.is_set()
        if running:
            self._cancel.set()
        response.success = running
        response.message = 'cancelling the running plan' if running else 'no plan is running'
        return response

    def _on_stream_timer(self) -> None:
        stream = self._stream
        if stream is None:
            return
        traj, t0 = stream
        t = time.monotonic() - t0
        lengths, _ = traj.sample(t)
        self._commands_pub.publish(conv.lengths_to_float64_multiarray(lengths))
        if t >= traj.duration and self._stream is stream:
            self._stream = None

    def _on_progress(self, charts: int, best: float, t0: float, stamp: str) -> None:
        self._status_pub.publish(conv.status_array(
            self._status_name, 'planning', f'planning: {charts} charts, distance to goal {best:.4g}',
            {'charts': charts, 'distance_to_goal': best, 'elapsed': time.monotonic() - t0,
             'request_stamp': stamp}, self.get_clock().now().to_msg(), level=conv.OK))

    # -- one request -------------------------------------------------------------------------
    def _serve(self, request: GetPlan.Request) -> Path:
        stamp = conv.stamp_to_str(request.goal.header.stamp)
        with self._state_lock:
            acquired = self._plan_lock.acquire(blocking=False)
            planner, config, settings = self._planner, self._config, self._settings
        if not acquired:
            outcome = Outcome('busy', 'another plan is running; request refused',
                              {'request_stamp': stamp}, conv.empty_path(settings.frame_id))
        else:
            try:
                self._cancel.clear()
                self._planning.set()
                outcome = self._plan(request, planner, config, settings, stamp)
            except Exception as exc:  # noqa: BLE001 - the node must keep serving
                self.get_logger().error(traceback.format_exc())
                outcome = Outcome('internal_error', f'{type(exc).__name__}: {exc}',
                                  {'request_stamp': stamp}, conv.empty_path(settings.frame_id))
            finally:
                self._planning.clear()
                with self._state_lock:
                    try:
                        if self._pending_apply:
                            self._pending_apply = False
                            self._apply_parameters()
                    except Exception:  # noqa: BLE001
                        self.get_logger().error('applying parameters failed:\n'
                                                + traceback.format_exc())
                    finally:
                        self._plan_lock.release()
        self._publish_status(outcome, config)
        return outcome.path

    def _plan(self, request: GetPlan.Request, planner: Planner, config: Any,
              settings: NodeSettings, stamp: str) -> Outcome:
        t_request = time.monotonic()
        frame = settings.frame_id
        base = {'request_stamp': stamp}

        def fail(status: str, message: str, **values: Any) -> Outcome:
            return Outcome(status, message, {**base, **values}, conv.empty_path(frame))

        tolerance = float(request.tolerance)
        if not (math.isfinite(tolerance) and tolerance >= 0):
            return fail('invalid_request', f'tolerance must be finite and >= 0, got {tolerance}')
        if request.goal.header.frame_id != frame:
            return fail('wrong_frame', f'goal frame_id {request.goal.header.frame_id!r} is not {frame!r}')
        if conv.is_empty_pose_stamped(request.start):
            if self._last_goal is None:
                return fail('no_previous_goal', 'empty start but no previous plan to start from')
            start = self._last_goal
        elif request.start.header.frame_id != frame:
            return fail('wrong_frame', f'start frame_id {request.start.header.frame_id!r} is not {frame!r}')
        else:
            start = conv.pose_stamped_to_pose(request.start)
        goal = conv.pose_stamped_to_pose(request.goal)
        result = planner.plan_poses(
            start, goal, cancelled=self._cancel.is_set, goal_tolerance=tolerance,
            progress=lambda charts, best: self._on_progress(charts, best, t_request, stamp))
        stats = result.stats
        values = {**base, 'planning_time': stats.get('wall_time', float('nan')),
                  'charts': stats.get('charts_created', 0),
                  'charts_expanded': stats.get('charts_expanded', 0),
                  'charts_total': stats.get('charts_total', 0),
                  'cost': result.cost, 'min_tension_margin': stats.get('min_tension_margin', float('nan')),
                  'strategy': stats.get('strategy', planner.settings.strategy)}
        if not result.success:
            return fail(result.status.value, result.message, **values)
        traj = time_cable_path(result.path, settings.max_speed, settings.max_acceleration,
                               settings.start_time)
        check = check_trajectory(planner.robot, traj, settings.max_speed, settings.max_acceleration)
        values.update(samples=len(result.path), trajectory_points=len(traj),
                      trajectory_duration=traj.duration, peak_speed=check.peak_speed,
                      peak_acceleration=check.peak_acceleration)
        if not check.ok:
            return fail('trajectory_rejected', f'the timed trajectory failed the safety check: '
                        f'{check.reason}; nothing published', **values)
        path_msg = conv.path_to_msg(traj.positions, traj.quaternions, frame,
                                    self.get_clock().now().to_msg())
        self._publish_plan(path_msg, traj, settings)
        self._last_goal = (traj.positions[-1].copy(), traj.quaternions[-1].copy())
        self._visualize(result.path, traj, planner, config)
        values['request_time'] = time.monotonic() - t_request
        return Outcome('found', result.message, values, path_msg)

    def _publish_plan(self, path_msg: Path, traj: Any, settings: NodeSettings) -> None:
        self._path_pub.publish(path_msg)
        if settings.publish:
            self._trajectory_pub.publish(conv.trajectory_to_joint_trajectory(traj, settings.joint_names))
            if settings.stream_rate > 0:
                self._stream = (traj, time.monotonic())

    def _visualize(self, path: Any, traj: Any, planner: Planner, config: Any) -> None:
        if self._viz is None:
            return
        try:
            self._viz.log_plan(planner.robot, path, traj.time_from_start, planner.atlas_summary(),
                               config.constraint, traj.indices)
        except Exception:  # noqa: BLE001 - drawing must never break planning
            self.get_logger().warning('rerun logging failed:\n' + traceback.format_exc())

    def _publish_status(self, outcome: Outcome, config: Any) -> None:
        hardware = config.robot.name if config is not None else ''
        self._status_pub.publish(conv.status_array(
            self._status_name, outcome.status, outcome.message, outcome.values,
            self.get_clock().now().to_msg(), hardware_id=hardware))
        text = f'plan_path: {outcome.status}: {outcome.message}'
        if outcome.status == 'found':
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    # -- shutdown ----------------------------------------------------------------------------
    def destroy_node(self) -> None:
        self._cancel.set()
        if self._viz is not None:
            viz, self._viz = self._viz, None
            problem = viz.close()
            if problem:
                self.get_logger().warning(f'rerun: {problem}')
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script ``cable-hexapod-planner-node``: spin the node until SIGINT / SIGTERM."""
    argv = sys.argv if args is None else args
    rclpy.init(args=argv)
    node = None
    code = 0
    try:
        node = CableHexapodPlannerNode()
        executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, InvalidParameterValueException, InvalidParameterTypeException) as exc:
        print(f"error: {NODE_NAME}: invalid parameters: {' '.join(str(exc).split())}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    raise SystemExit(main())
