"""
Every way a planning request can end, and what each ending means to a caller, in one place.

:class:`PlanStatus` is what the planner decides; :class:`TimingStatus` how the timing of a
found path ended; :class:`ServiceStatus` adds what a server of requests decides around them
(busy, a wrong frame, a trajectory the independent check refused, ...).
Each status has a severity (the ROS diagnostic level) and an exit code (the command line and
the client), read from :data:`OUTCOMES` and nowhere else.
"""

from __future__ import annotations

from enum import Enum, IntEnum


class PlanStatus(str, Enum):
    """How the planner ended a request."""

    FOUND = 'found'
    NO_PATH = 'no_path'
    BUDGET_EXCEEDED = 'budget_exceeded'
    TIMEOUT = 'timeout'
    CANCELLED = 'cancelled'
    START_INFEASIBLE = 'start_infeasible'
    GOAL_INFEASIBLE = 'goal_infeasible'
    START_IN_COLLISION = 'start_in_collision'
    GOAL_IN_COLLISION = 'goal_in_collision'
    START_OFF_CONSTRAINT = 'start_off_constraint'
    GOAL_OFF_CONSTRAINT = 'goal_off_constraint'
    INVALID_REQUEST = 'invalid_request'
    VERIFICATION_FAILED = 'verification_failed'
    COVERED = 'covered'     # cover: the whole connected component of the start is charted


class TimingStatus(str, Enum):
    """How the timing of a found path ended (planning/timing.py); only TIMED has a trajectory."""

    TIMED = 'timed'
    TIMING_INFEASIBLE = 'timing_infeasible'     # a limit violated at rest, or not controllable
    TIMING_TOO_SLOW = 'timing_too_slow'         # cannot move, or longer than max_duration
    TIMING_OUTSIDE_CORRIDOR = 'timing_outside_corridor'     # the spline leaves the corridor
    TIMING_NOT_CONVERGED = 'timing_not_converged'   # the smoothed timing still oversteps
    TIMING_INVALID = 'timing_invalid'           # the path cannot be timed (e.g. one pose)


class ServiceStatus(str, Enum):
    """How a server of plan requests ended one before, beside or after the planner."""

    PLANNING = 'planning'                   # progress, not an ending
    BUSY = 'busy'
    WRONG_FRAME = 'wrong_frame'
    NO_PREVIOUS_GOAL = 'no_previous_goal'
    TRAJECTORY_REJECTED = 'trajectory_rejected'
    INTERNAL_ERROR = 'internal_error'


class ExitCode(IntEnum):
    """Exit codes of ``cable-hexapod-planner`` and ``cable-hexapod-plan``."""

    SUCCESS = 0         # a path found (plan, client), a pose feasible (check), a map drawn,
    #                     a component covered (cover)
    FAILURE = 1         # no path, budget, timeout, cancelled, refused after planning; infeasible
    BAD_INPUT = 2       # the request or the arguments (or no service to ask)
    NO_ANSWER = 3       # the client heard nothing back in time


class Severity(str, Enum):
    """How bad an ending is (the diagnostic levels OK, WARN, ERROR)."""

    OK = 'ok'
    WARN = 'warn'
    ERROR = 'error'


_OK, _WARN, _ERROR = Severity.OK, Severity.WARN, Severity.ERROR
_FOUND, _NOT_FOUND, _BAD = ExitCode.SUCCESS, ExitCode.FAILURE, ExitCode.BAD_INPUT
#: status value -> (severity, exit code)
OUTCOMES: dict[str, tuple[Severity, ExitCode]] = {
    PlanStatus.FOUND: (_OK, _FOUND),
    PlanStatus.NO_PATH: (_ERROR, _NOT_FOUND),
    PlanStatus.BUDGET_EXCEEDED: (_WARN, _NOT_FOUND),
    PlanStatus.TIMEOUT: (_WARN, _NOT_FOUND),
    PlanStatus.CANCELLED: (_WARN, _NOT_FOUND),
    PlanStatus.START_INFEASIBLE: (_ERROR, _BAD),
    PlanStatus.GOAL_INFEASIBLE: (_ERROR, _BAD),
    PlanStatus.START_IN_COLLISION: (_ERROR, _BAD),
    PlanStatus.GOAL_IN_COLLISION: (_ERROR, _BAD),
    PlanStatus.START_OFF_CONSTRAINT: (_ERROR, _BAD),
    PlanStatus.GOAL_OFF_CONSTRAINT: (_ERROR, _BAD),
    PlanStatus.INVALID_REQUEST: (_ERROR, _BAD),
    PlanStatus.VERIFICATION_FAILED: (_ERROR, _NOT_FOUND),
    PlanStatus.COVERED: (_OK, _FOUND),
    TimingStatus.TIMED: (_OK, _FOUND),
    TimingStatus.TIMING_INFEASIBLE: (_ERROR, _NOT_FOUND),
    TimingStatus.TIMING_TOO_SLOW: (_ERROR, _NOT_FOUND),
    TimingStatus.TIMING_OUTSIDE_CORRIDOR: (_ERROR, _NOT_FOUND),
    TimingStatus.TIMING_NOT_CONVERGED: (_ERROR, _NOT_FOUND),
    TimingStatus.TIMING_INVALID: (_ERROR, _NOT_FOUND),
    ServiceStatus.PLANNING: (_OK, _NOT_FOUND),
    ServiceStatus.BUSY: (_WARN, _NOT_FOUND),
    ServiceStatus.WRONG_FRAME: (_ERROR, _BAD),
    ServiceStatus.NO_PREVIOUS_GOAL: (_ERROR, _BAD),
    ServiceStatus.TRAJECTORY_REJECTED: (_ERROR, _NOT_FOUND),
    ServiceStatus.INTERNAL_ERROR: (_ERROR, _NOT_FOUND),
}


def severity(status: str) -> Severity:
    """Return the severity of a status value (an unknown one is an error)."""
    return OUTCOMES.get(status, (_ERROR, _NOT_FOUND))[0]


def exit_code(status: str) -> ExitCode:
    """Return the exit code of a status value (an unknown one: not found)."""
    return OUTCOMES.get(status, (_ERROR, _NOT_FOUND))[1]
