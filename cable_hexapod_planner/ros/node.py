"""
The ROS 2 node: a plan-path service backed by the continuation planner.

Winch trajectories, planner status, cancel and rerun output.  Wiring only: the planning core
knows nothing of ROS; one request is served by :mod:`.plan_requests`, the parameters are
:mod:`.parameters` (rows of :mod:`...settings`), message conversions :mod:`.conversions`, the
names :mod:`.interface`, drawing :mod:`...viz.rerun_recording`.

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
    a PlanStatus, TimingStatus or ServiceStatus value of :mod:`...planning.status`, the one
    list), ``planning_time`` [s], ``charts`` (created by this request), ``cost`` (the
    planner's metric), ``min_tension_margin`` [N] (quasi-static, of the path),
    ``min_cable_distance`` and ``min_obstacle_distance`` [m] (inf: nothing of that kind
    checked) and ``closest_pair``; the timing's and the check's values (``time_scaling``,
    ``trajectory_duration`` [s], ``peak_speed``, ``peak_acceleration``,
    ``min_dynamic_tension_margin`` [N], ``limiting_constraint``, ``worst_limit``, ...) and
    ``request_stamp`` (the goal's header.stamp, echoed so that a caller finds its own answer).
    The README's "The ROS 2 node" lists them all.  While planning:
    progress statuses (level OK) with ``status`` = planning, ``charts``, ``distance_to_goal``
    and ``elapsed``.
``~/path`` (nav_msgs/Path, reliable, transient local, depth 1): the last successful plan.
``~/markers`` (visualization_msgs/MarkerArray, transient local, depth 1)
    In ``frame_id``: the obstacles, and after a plan the path, the platform body and the cables
    at its end coloured by tension margin (:mod:`.markers`); again after every change.
``winch_controller/joint_trajectory`` (trajectory_msgs/JointTrajectory)
    After a successful plan (``trajectory.publish``): joint_names the six winches,
    positions the cable lengths [m], velocities [m/s] and accelerations [m/s^2] (time-optimal:
    the controller interpolates quintic splines; quasi-static: no accelerations, cubic), 0 at
    both ends, time_from_start strictly increasing from ``trajectory.start_time`` > 0 (the
    first point is the start pose), header.stamp 0; timed as ``trajectory.time_scaling`` asks
    (default time_optimal: the shortest motion whose dynamic tensions f -/+ v stay inside the
    tension limits and whose winches stay within ``trajectory.max_speed`` and
    ``max_acceleration``).
``winch_controller/commands`` (std_msgs/Float64MultiArray)
    With ``trajectory.stream_rate`` > 0 Hz: the six lengths [m] of the same trajectory, sampled
    as the controller interpolates it.

Safety: before anything is published the timed trajectory is checked independently and
densely, with the platform's inertia (:func:`...planning.trajectory_check.check_trajectory`);
a failure publishes nothing and reports ``trajectory_rejected`` with the worst sample, a timing
that cannot be found reports its timing_* status with the limiting constraint.

Parameters: the flat names of a config file (robot.*, limits.*, wrench.*, constraint.*,
queries.*, collision.*, planner.*, dynamics.*; every one is a row of :mod:`...settings`) plus
``frame_id``, ``trajectory.*`` (the winch limits, the timing, publishing) and
``rerun.{mode, path, url}``.  Each is validated by a callback registered
before declaring, so a bad file fails at start with the reason; at runtime a rejected change
returns the reason.  Planner settings may change at runtime; a change of geometry (robot,
limits, wrench, constraint) rebuilds the model and drops the kept atlas and the last goal.
``planner.atlas_file`` names an atlas file (``plan --save-atlas``, ``cover``) the planner
starts from whenever it starts an atlas; a file built for another robot, limits, wrench,
constraint or atlas settings (or not readable) fails the start with the reason, and a runtime
change that would use it is refused with the reason.
A change of the collision parameters (an obstacle's pose, size, ..., or which of the declared
obstacles collision.obstacles lists) keeps the atlas and drops the collision verdicts of its
edges; an obstacle new at runtime needs its parameters declared, i.e. a restart with them.
Changes made while a plan runs are applied when it ends.  ``trajectory.joint_names`` and
``rerun.*`` are read-only.
"""

from __future__ import annotations

from collections.abc import Sequence
import gc
import re
import sys
import threading
import time
import traceback
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterUninitializedException)
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from . import conversions as conv
from . import interface as names
from .markers import scene_markers
from .parameters import (build_configuration, check_parameter, declared_defaults, descriptor,
                         NodeConfiguration, ParameterError)
from .plan_requests import Outcome, plan_request, refused
from ..files.ros_arguments import (check_parameters_file, command_line_parameters,
                                   parameter_files)
from ..model.dynamics import weight_mismatch
from ..model.pose_parameters import Pose
from ..planning.planner import Planner
from ..planning.status import ExitCode, ServiceStatus

EXECUTOR_THREADS = 8


class CableHexapodPlannerNode(Node):
    """The planner node (see the module docstring for its interface)."""

    def __init__(self, argv: Sequence[str] = (), **kwargs: Any) -> None:
        # -p values win over the parameter files, whatever their type (rcl keeps a file's
        # number over a -p array): the node's own command line and its cli_args
        given = command_line_parameters([*argv, *(kwargs.get('cli_args') or [])],
                                        names.NODE_NAME)
        kwargs['parameter_overrides'] = [Parameter(name, value=value)
                                         for name, value in given.items()] + list(
            kwargs.get('parameter_overrides', None) or [])
        super().__init__(names.NODE_NAME, **kwargs)
        self._state_lock = threading.Lock()     # guards planner/config swaps and _pending
        self._plan_lock = threading.Lock()      # held while a plan runs: one at a time
        self._cancel = threading.Event()
        self._planning = threading.Event()      # set while the planner runs (what cancel stops)
        self._pending: NodeConfiguration | None = None   # validated, applied after the plan
        self._candidate: NodeConfiguration | None = None  # validated by the last set callback
        self._ready = False
        self._planner: Planner | None = None
        self._configuration: NodeConfiguration | None = None
        self._last_goal: Pose | None = None
        self._last_path = None                  # the last plan, for ~/markers
        self._stream: tuple[Any, float] | None = None
        self._stream_timer = None
        self._stream_period = 0.0
        self._viz = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._declare_parameters()
        configuration = build_configuration(self._values())
        self._create_interfaces(configuration)
        self._ready = True
        self._apply(configuration)
        self._create_services()   # last: a client that finds the service finds the node ready
        self.get_logger().info(
            f'planning for {configuration.config.robot.name} on '
            f"{self.get_parameter('constraint.type').value}: service "
            f'{self._plan_service.service_name}')

    @property
    def _settings(self):
        """Return the node settings in effect."""
        return self._configuration.node

    # -- parameters --------------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        overrides = {n: p.value for n, p in self._parameter_overrides.items()}
        for name, value in overrides.items():     # the first bad value, with our reason
            reason = check_parameter(name, value)
            if reason:
                raise ParameterError(reason)
        defaults = declared_defaults(overrides)
        for name, default in defaults.items():
            self.declare_parameter(name, default, descriptor(name))
        unknown = sorted(n for n in overrides
                         if not self.has_parameter(n) and not n.startswith('qos_overrides.'))
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(unknown)}")

    def _values(self) -> dict[str, Any]:
        """All set parameters of this node (unset ones left out)."""
        values = {}
        for name in self._parameters:
            try:
                value = self.get_parameter(name).value
            except ParameterUninitializedException:
                continue
            if value is not None:
                values[name] = value
        return values

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """
        Validate a parameter change: each value alone, and once running the whole set.

        Once running, the whole set with the changes is built into the configuration that will
        be applied.
        """
        for p in params:
            if p.type_ != Parameter.Type.NOT_SET:
                reason = check_parameter(p.name, p.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        if not self._ready:
            return SetParametersResult(successful=True)
        values = self._values()
        for p in params:
            if p.type_ == Parameter.Type.NOT_SET:
                values.pop(p.name, None)        # unset (dynamically typed parameters)
            else:
                values[p.name] = p.value
        try:
            self._candidate = build_configuration(values)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        if not self._ready:
            return
        with self._state_lock:
            configuration = self._candidate
            if self._plan_lock.acquire(blocking=False):
                try:
                    self._apply(configuration)
                finally:
                    self._plan_lock.release()
            else:
                self._pending = configuration   # applied when the running plan ends

    def _apply(self, configuration: NodeConfiguration) -> None:
        """Make the planner and the node settings match a validated configuration."""
        config = configuration.config
        previous = self._configuration
        if self._planner is None or configuration.geometry != previous.geometry:
            if self._planner is not None:
                self.get_logger().info('geometry changed: model rebuilt, atlas dropped')
            self._planner = configuration.fresh_planner
            self._last_goal = self._last_path = None
            if self._viz is not None:
                self._viz.log_robot(config.robot, config.constraint, config.collision)
        elif configuration.planner != previous.planner:
            if self._planner.keeps_atlas(configuration.planner):
                self._planner.update_settings(configuration.planner)
            else:   # a new atlas: the validated planner's, read once from planner.atlas_file
                self._planner = configuration.fresh_planner
        mismatch = weight_mismatch(configuration.node.body, config.robot.ellipsoid)
        if mismatch:
            self.get_logger().warning(f'dynamics: {mismatch}')
        if previous is not None and configuration.collision != previous.collision:
            self._collision_changed(configuration, previous)
        self._configuration = configuration
        self._configure_stream(configuration.node.stream_rate)
        self._publish_markers()

    def _collision_changed(self, configuration: NodeConfiguration,
                           previous: NodeConfiguration) -> None:
        """Check the kept atlas's edges against the new obstacles (the atlas itself is kept)."""
        if configuration.geometry == previous.geometry:
            self._planner.set_collision(configuration.config.collision)
            self.get_logger().info('collision parameters changed: the atlas is kept, the '
                                   'collision verdicts of its edges are dropped and found again')
            if self._viz is not None:
                config = configuration.config
                self._viz.log_robot(config.robot, config.constraint, config.collision)

    def _publish_markers(self) -> None:
        """Publish ~/markers: the obstacles and, after a plan, the plan and the robot."""
        configuration = self._configuration
        self._markers_pub.publish(scene_markers(
            configuration.node.frame_id, self.get_clock().now().to_msg(),
            configuration.config.robot, configuration.config.collision, self._last_path))

    # -- ROS interfaces ----------------------------------------------------------------------
    def _create_interfaces(self, configuration: NodeConfiguration) -> None:
        self._plan_group = ReentrantCallbackGroup()       # so a second request can be refused
        self._control_group = MutuallyExclusiveCallbackGroup()
        self._stream_group = MutuallyExclusiveCallbackGroup()
        self._status_pub = self.create_publisher(DiagnosticArray, names.PLAN_STATUS, 100)
        self._path_pub = self.create_publisher(Path, names.PATH, names.LATCHED_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, names.MARKERS, names.LATCHED_QOS)
        self._trajectory_pub = self.create_publisher(JointTrajectory, names.JOINT_TRAJECTORY, 10)
        self._commands_pub = self.create_publisher(Float64MultiArray, names.COMMANDS, 10)
        self._status_name = f'{self.get_fully_qualified_name()}: plan_path'
        rerun = configuration.rerun
        if rerun['mode'] != 'off':
            from ..viz.rerun_recording import Visualizer  # the only rerun user: imported when used

            self._viz = Visualizer.create(rerun['mode'], rerun['path'], rerun['url'])
        self.context.on_shutdown(self._cancel.set)

    def _create_services(self) -> None:
        self._plan_service = self.create_service(GetPlan, names.PLAN_PATH, self._on_plan_path,
                                                 qos_profile=names.SERVICE_QOS,
                                                 callback_group=self._plan_group)
        self._cancel_service = self.create_service(Trigger, names.CANCEL, self._on_cancel,
                                                   qos_profile=names.SERVICE_QOS,
                                                   callback_group=self._control_group)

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
    def _on_plan_path(self, request: GetPlan.Request,
                      response: GetPlan.Response) -> GetPlan.Response:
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
        lengths = traj.sample(t)[0]
        self._commands_pub.publish(conv.lengths_to_float64_multiarray(lengths))
        if t >= traj.duration and self._stream is stream:
            self._stream = None

    def _on_progress(self, charts: int, best: float, t0: float, stamp: str) -> None:
        self._status_pub.publish(conv.status_array(
            self._status_name, ServiceStatus.PLANNING.value,
            f'planning: {charts} charts, distance to goal {best:.4g}',
            {'charts': charts, 'distance_to_goal': best, 'elapsed': time.monotonic() - t0,
             'request_stamp': stamp}, self.get_clock().now().to_msg()))

    # -- one request -------------------------------------------------------------------------
    def _serve(self, request: GetPlan.Request) -> Path:
        stamp = conv.stamp_to_str(request.goal.header.stamp)
        with self._state_lock:
            acquired = self._plan_lock.acquire(blocking=False)
            planner, configuration = self._planner, self._configuration
        settings = configuration.node
        if not acquired:
            outcome = refused(ServiceStatus.BUSY.value, 'another plan is running; request refused',
                              settings.frame_id)
        else:
            try:
                self._cancel.clear()
                self._planning.set()
                outcome = self._plan(request, planner, settings, stamp)
            except Exception as exc:  # noqa: BLE001 - the node must keep serving
                self.get_logger().error(traceback.format_exc())
                outcome = refused(ServiceStatus.INTERNAL_ERROR.value,
                                  f'{type(exc).__name__}: {exc}', settings.frame_id)
            finally:
                self._planning.clear()
                with self._state_lock:
                    pending, self._pending = self._pending, None
                    try:
                        if pending is not None:
                            self._apply(pending)
                    finally:
                        self._plan_lock.release()
        outcome.values['request_stamp'] = stamp
        self._publish_status(outcome, configuration)
        return outcome.path

    def _plan(self, request: GetPlan.Request, planner: Planner, settings: Any,
              stamp: str) -> Outcome:
        t0 = time.monotonic()
        outcome = plan_request(
            request, planner, settings, self._last_goal, self._cancel.is_set,
            lambda charts, best: self._on_progress(charts, best, t0, stamp),
            lambda: self.get_clock().now().to_msg())
        if outcome.trajectory is not None:
            traj = outcome.trajectory
            self._path_pub.publish(outcome.path)
            if settings.publish:
                self._trajectory_pub.publish(
                    conv.trajectory_to_joint_trajectory(traj, settings.joint_names))
                if settings.stream_rate > 0:
                    self._stream = (traj, time.monotonic())
            self._last_goal = Pose(traj.positions[-1].copy(), traj.quaternions[-1].copy())
            self._last_path = outcome.result.path
            self._publish_markers()
            self._visualize(outcome, planner)
        return outcome

    def _visualize(self, outcome: Outcome, planner: Planner) -> None:
        if self._viz is None:
            return
        try:
            self._viz.log_plan(planner.robot, outcome.result.path, planner.atlas_summary(),
                               planner.constraint, outcome.timed.check.replay, planner.collision)
        except Exception:  # noqa: BLE001 - drawing must never break planning
            self.get_logger().warning('rerun logging failed:\n' + traceback.format_exc())

    def _publish_status(self, outcome: Outcome, configuration: NodeConfiguration) -> None:
        self._status_pub.publish(conv.status_array(
            self._status_name, outcome.status, outcome.message, outcome.values,
            self.get_clock().now().to_msg(), hardware_id=configuration.config.robot.name))
        text = f'plan_path: {outcome.status}: {outcome.message}'
        if outcome.trajectory is not None:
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
    """
    Run the console script ``cable-hexapod-planner-node``: the node until SIGINT / SIGTERM.

    Bad parameters (a parameter file rcl cannot read, a ``-p`` value, a value the settings
    refuse) end the process with one ``error:`` line and exit code 2, never a traceback.
    """
    argv = list(sys.argv if args is None else args)
    node = None
    code = 0
    try:
        for path in parameter_files(argv):
            check_parameters_file(path)
        command_line_parameters(argv, names.NODE_NAME)
        _init_rclpy(argv)
        _freeze_loaded_objects()
        node = CableHexapodPlannerNode(argv=argv)
        executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException, InvalidParameterTypeException) as exc:
        print(f"error: {names.NODE_NAME}: invalid parameters: {' '.join(str(exc).split())}",
              file=sys.stderr)
        code = int(ExitCode.BAD_INPUT)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _freeze_loaded_objects() -> None:
    """
    Exempt every object loaded so far from Python's garbage collector.

    The libraries' objects (numba, scipy, rclpy) live as long as the process: frozen, they are
    never scanned again, where each full collection of them paused a request for 65-80 ms.  The
    planner and its atlas are made after, so a replaced one is still collected.
    """
    gc.collect()
    gc.freeze()


def _init_rclpy(argv: list[str]) -> None:
    """Call rclpy.init; its failure to read the ROS arguments becomes a one-line ValueError."""
    try:
        rclpy.init(args=argv)
    except RuntimeError as exc:   # rclpy's RCLError: rcl could not parse the arguments
        text = ' '.join(str(exc).split())
        found = re.search(r"Couldn't parse (.*?)(?:, at /|$)", text)
        raise ValueError(f'rcl could not parse {found.group(1)}' if found else text) from None


if __name__ == '__main__':
    raise SystemExit(main())
