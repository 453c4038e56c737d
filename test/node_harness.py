"""
The planner node and a tester node in one process, one executor (discovery OFF, conftest.py).

Each harness runs the node and a tester node in one MultiThreadedExecutor of a private
context; the tester's service calls are polled, so the test thread never spins.
"""
from contextlib import contextmanager
import threading
import time

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.orientation import matrix_to_quaternion, tilt_torsion_to_matrix
from cable_hexapod_planner.ros import conversions as conv
from cable_hexapod_planner.ros.interface import SERVICE_QOS
from cable_hexapod_planner.ros.node import CableHexapodPlannerNode
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from nav_msgs.srv import GetPlan
import numpy as np
import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

ROBOT2 = shipped_config_path('robot2_sphere')
CFG = load_config(ROBOT2)
NODE = '/cable_hexapod_planner'


def pose_of(params, frame='base'):
    p, tau = CFG.constraint.pose(np.asarray(params, float))
    return conv.pose_to_pose_stamped(p, matrix_to_quaternion(tilt_torsion_to_matrix(tau)), frame)


def raw_pose(position, quaternion, frame='base'):
    return conv.pose_to_pose_stamped(position, quaternion, frame)


def request(start, goal, tolerance=0.0):
    req = GetPlan.Request(tolerance=tolerance)
    if start is not None:
        req.start = start
    req.goal = goal
    return req


_stamps = iter(range(1, 10 ** 9))


class Harness:
    """The planner node, a tester node with clients and recorders, one executor thread."""

    def __init__(self, args=(), params_file=ROBOT2):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        cli = ['--ros-args'] + (['--params-file', str(params_file)] if params_file else [])
        for arg in args:
            cli += ['-p', arg]
        try:
            self.node = CableHexapodPlannerNode(context=self.context, cli_args=cli)
        except BaseException:
            rclpy.shutdown(context=self.context)
            raise
        self.tester = rclpy.create_node('tester', context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=8, context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.tester)
        self.plan_client = self.tester.create_client(GetPlan, f'{NODE}/plan_path',
                                                     qos_profile=SERVICE_QOS)
        self.cancel_client = self.tester.create_client(Trigger, f'{NODE}/cancel')
        self.statuses, self.trajectories, self.paths, self.commands = [], [], [], []
        self.tester.create_subscription(DiagnosticArray, f'{NODE}/plan_status',
                                        lambda m: self.statuses.append(m.status[0]), 100)
        self.tester.create_subscription(JointTrajectory, 'winch_controller/joint_trajectory',
                                        self.trajectories.append, 10)
        self.tester.create_subscription(Float64MultiArray, 'winch_controller/commands',
                                        self.commands.append, 1000)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.tester.create_subscription(PathMsg, f'{NODE}/path', self.paths.append, latched)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        assert self.wait(self.plan_client.service_is_ready, 10.0)
        assert self.wait(lambda: self.tester.count_publishers(f'{NODE}/plan_status') > 0, 10.0)

    def _spin(self):
        while not self.stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        # the spin loop ends before the executor shuts down: a task finishing in spin_once
        # after shutdown would schedule its callbacks on an executor without a guard
        self.stop.set()
        self.thread.join(10.0)
        self.executor.shutdown(timeout_sec=10.0)
        self.node.destroy_node()
        self.tester.destroy_node()
        rclpy.shutdown(context=self.context)

    @staticmethod
    def wait(condition, timeout):
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.01)
        return True

    def call_async(self, req, client=None):
        stamp = next(_stamps)
        req.goal.header.stamp.sec, req.goal.header.stamp.nanosec = stamp, 0
        future = (client or self.plan_client).call_async(req)
        future.stamp = conv.stamp_to_str(req.goal.header.stamp)
        return future

    def result(self, future, timeout=60.0):
        """(path message, final status as (status, message, values)) of a call."""
        assert self.wait(future.done, timeout), 'no answer from the plan service'
        assert self.wait(lambda: self.final(future.stamp) is not None, 5.0), 'no final status'
        return future.result().plan, self.final(future.stamp)

    def final(self, stamp):
        for entry in list(self.statuses):
            values = conv.diagnostic_values(entry)
            if values.get('request_stamp') == stamp and values['status'] != 'planning':
                return values['status'], entry.message, values, entry.level
        return None

    def plan(self, req, timeout=60.0):
        return self.result(self.call_async(req), timeout)

    def call(self, client, req, timeout=10.0):
        future = client.call_async(req)
        assert self.wait(future.done, timeout)
        return future.result()


@contextmanager
def harness(*args, params_file=ROBOT2):
    h = Harness(args, params_file)
    try:
        yield h
    finally:
        h.close()
