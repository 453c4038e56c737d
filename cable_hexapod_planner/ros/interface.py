"""
The node's ROS interface: its name, the names of its services and topics, their QoS.

Names starting with ``~/`` are private to the node (``<namespace>/cable_hexapod_planner/...``),
the others relative to its namespace; the default full names are for a node in ``/``.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NODE_NAME = 'cable_hexapod_planner'

PLAN_PATH = '~/plan_path'              # nav_msgs/srv/GetPlan
CANCEL = '~/cancel'                    # std_srvs/srv/Trigger
PLAN_STATUS = '~/plan_status'          # diagnostic_msgs/DiagnosticArray
PATH = '~/path'                        # nav_msgs/Path, transient local
MARKERS = '~/markers'                  # visualization_msgs/MarkerArray, transient local
JOINT_TRAJECTORY = 'winch_controller/joint_trajectory'  # trajectory_msgs/JointTrajectory
COMMANDS = 'winch_controller/commands'  # std_msgs/Float64MultiArray


def full_name(name: str, namespace: str = '/') -> str:
    """Return the full name of one of the names above in a namespace ('/' by default)."""
    ns = namespace.rstrip('/')
    if name.startswith('~/'):
        return f'{ns}/{NODE_NAME}/{name[2:]}'
    return f'{ns}/{name}'


#: the plan service of a node in the root namespace
PLAN_SERVICE = full_name(PLAN_PATH)

#: request queues of the services, on both sides: every request of a burst is kept until it is
#: answered (the default, keep the last 10, drops the rest of a burst without a word)
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
#: ~/path: the last plan, for late subscribers too
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
