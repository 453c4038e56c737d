"""
Rerun visualisation of the robot, its plans and the atlas: the only module importing rerun.

Headless only: a :class:`Visualizer` saves to an .rrd file or connects to a running viewer
(gRPC URL); it never spawns a viewer.  What it logs (entity paths, base frame, SI units):

static
  world                       view coordinates (right-handed, z down: the base frame of the paper)
  world/base/anchors          Points3D, the base anchors A1..A6
  world/platform/anchors      Points3D, the platform anchors B1..B6 (platform frame)
  world/platform/outline      LineStrips3D through the platform anchors
  world/wrench/ellipsoid      Ellipsoids3D, the force part of the wrench ellipsoid K
                              (projection onto the forces, drawn at ``force_scale`` m/N)
  wrench/ellipsoid            TextDocument, centre w0, matrix E and load point of K
  constraint                  TextDocument, the pose constraint
                              (world/constraint/sphere: its sphere)
  plots/tension/limits/*      Scalars, f_min and f_max (one row per plan start and end)
  world/obstacles/<name>      the obstacles of the collision model (Boxes3D, Ellipsoids3D,
                              Cylinders3D, Mesh3D; a half-space as a 2 m square on its plane)
  world/platform/body         Mesh3D, the platform body of the collision model

per plan, on the timelines ``time`` (trajectory time [s], plans one after the other) and
``sample`` (knot index, cumulative over plans), at the knots of the checked trajectory (the
poses the cables impose, as the check replayed them)
  world/platform              Transform3D, the platform moving along the path
  world/cables                LineStrips3D A_i -> p + R B_i, coloured by the dynamic tension
                              margin (red: at a tension limit, green: a quarter of the range away)
  world/cable_clearance       the same cables, coloured by clearance: each cable's least
                              collision margin (red: touching, green: ``CLEARANCE_SCALE`` away)
  world/wrench                Transform3D, the load point (K translates with it, parallel to base)
  world/wrench/w0             Arrows3D, the centre force of K
  world/path                  LineStrips3D, the planned path of the platform origin
  world/atlas/centres, world/atlas/edges          chart centres (platform positions) and edges
  atlas/params/centres, atlas/params/edges        the same in the first two constraint params
                              (colours: expanded blue, open orange, border grey)
  plots/cable_length/cable_<i>                    Scalars [m]
  plots/cable_speed/cable_<i>                     Scalars [m/s]
  plots/tension/cable_<i>/{f0,min,max}            Scalars [N]: the quasi-static envelope f0 - v,
                                                  f0 + v (Fig. 7) at the same poses
  plots/tension/cable_<i>/{f,dynamic_min,dynamic_max}  Scalars [N]: the dynamic tensions f and
                                                  their envelope f - v, f + v in motion
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import rerun as rr

from .colors import margin_colors
from ..model.collision import CollisionModel
from ..model.constraints import SphereConstraint
from ..model.orientation import frame_along, matrix_to_quaternion
from ..model.robot import HexapodRobot, N_CABLES
from ..planning.cable_path import CablePath
from ..planning.trajectory_check import Replay

APPLICATION_ID = 'cable_hexapod_planner'
MODES = ('off', 'save', 'connect')
#: metres of arrow / ellipsoid per newton in the 3-D view
FORCE_SCALE = 0.01
#: at most this many 3-D frames (platform, cables) per plan
MAX_FRAMES = 400
#: clearance [m] drawn fully green
CLEARANCE_SCALE = 0.02
#: side of the square drawn for a half-space [m]
HALFSPACE_SIDE = 2.0
_OBSTACLE_COLOUR = (140, 140, 155, 160)

_EXPANDED = (40, 110, 220)
_OPEN = (240, 150, 30)
_BORDER = (150, 150, 150)


@dataclass(frozen=True)
class _Motion:
    """The frames of one plan on the timeline: times, poses, lengths, speeds and tensions."""

    times: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    lengths: np.ndarray
    speeds: np.ndarray | None
    tensions: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    f0: np.ndarray
    v: np.ndarray

    @classmethod
    def of_replay(cls, replay: Replay) -> '_Motion':
        """Return the checked trajectory at its knots (tensions in motion)."""
        k, dyn = replay.knot_index, replay.dynamic
        return cls(replay.times[k], replay.positions[k], replay.rotations[k],
                   replay.lengths[k], replay.speeds[k], dyn.tensions[k], dyn.tension_min[k],
                   dyn.tension_max[k], dyn.f0[k], dyn.v[k])

    @classmethod
    def of_path(cls, path: CablePath) -> '_Motion':
        """Return the path's samples, the path parameter as time (quasi-static tensions)."""
        v = path.tension_max - path.f0
        return cls(path.s, path.positions, path.rotations, path.cable_lengths, None, path.f0,
                   path.tension_min, path.tension_max, path.f0, v)

    def series(self, i: int) -> list[tuple[str, np.ndarray]]:
        """Return the (entity, values) of cable i's time series."""
        out = [(f'plots/cable_length/cable_{i + 1}', self.lengths[:, i]),
               (f'plots/tension/cable_{i + 1}/f0', self.f0[:, i]),
               (f'plots/tension/cable_{i + 1}/min', self.f0[:, i] - self.v[:, i]),
               (f'plots/tension/cable_{i + 1}/max', self.f0[:, i] + self.v[:, i])]
        if self.speeds is not None:
            out += [(f'plots/cable_speed/cable_{i + 1}', self.speeds[:, i]),
                    (f'plots/tension/cable_{i + 1}/f', self.tensions[:, i]),
                    (f'plots/tension/cable_{i + 1}/dynamic_min', self.tension_min[:, i]),
                    (f'plots/tension/cable_{i + 1}/dynamic_max', self.tension_max[:, i])]
        return out


class Visualizer:
    """Logs robots, plans and atlases to one rerun recording (file or viewer URL)."""

    def __init__(self, recording: rr.RecordingStream, force_scale: float = FORCE_SCALE) -> None:
        self.rec = recording
        self.force_scale = force_scale
        self.time_offset = 0.0
        self.sample_offset = 0
        self.plans = 0

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def create(cls, mode: str, path: str = '', url: str = '',
               application_id: str = APPLICATION_ID,
               recording_id: str | None = None) -> 'Visualizer | None':
        """None for mode "off"; a recording saved to ``path`` ("save") or sent to ``url``."""
        if mode not in MODES:
            raise ValueError(f"rerun mode must be one of {', '.join(MODES)}, got {mode!r}")
        if mode == 'off':
            return None
        rec = rr.RecordingStream(application_id, recording_id=recording_id)
        if mode == 'save':
            if not path:
                raise ValueError('rerun path must be set when the mode is save')
            rec.save(path)
        else:
            if not url:
                raise ValueError('rerun url must be set when the mode is connect')
            rec.connect_grpc(url)
        return cls(rec)

    def close(self, timeout: float = 10.0) -> str:
        """
        Flush and close the sink (the .rrd file is complete afterwards).

        Returns "" or why not all was sent.

        Never raises: with mode "connect" and no viewer listening, the data is dropped.
        """
        problem = ''
        try:
            self.rec.flush(timeout_sec=timeout)
        except RuntimeError as exc:
            problem = str(exc)
        finally:
            self.rec.disconnect()
        return problem

    # -- static content ----------------------------------------------------------------------
    def log_robot(self, robot: HexapodRobot, constraint: Any = None,
                  collision: CollisionModel | None = None) -> None:
        """Anchors, platform outline, the wrench ellipsoid, the tension limits, the obstacles."""
        rec = self.rec
        if collision is not None:
            self._log_scene(collision)
        rec.log('world', rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        labels = [f'A{i + 1}' for i in range(N_CABLES)]
        rec.log('world/base/anchors', rr.Points3D(robot.base_anchors, labels=labels,
                                                  radii=0.006, colors=(90, 90, 90)), static=True)
        rec.log('world/platform/anchors',
                rr.Points3D(robot.platform_anchors, labels=[f'B{i + 1}' for i in range(N_CABLES)],
                            radii=0.005, colors=(30, 30, 30)), static=True)
        outline = np.vstack([robot.platform_anchors, robot.platform_anchors[:1]])
        rec.log('world/platform/outline', rr.LineStrips3D([outline], colors=(30, 30, 30),
                                                          radii=0.002), static=True)
        ell = robot.ellipsoid
        e_inv = np.linalg.inv(ell.matrix)
        vals, vecs = np.linalg.eigh(0.5 * (e_inv[:3, :3] + e_inv[:3, :3].T))
        if np.linalg.det(vecs) < 0:
            vecs[:, 0] *= -1
        quat = matrix_to_quaternion(vecs)
        rec.log('world/wrench/ellipsoid',
                rr.Ellipsoids3D(half_sizes=[np.sqrt(np.maximum(vals, 0)) * self.force_scale],
                                centers=[np.asarray(ell.center[:3]) * self.force_scale],
                                quaternions=[rr.Quaternion(xyzw=quat)], colors=(160, 60, 200)),
                static=True)
        text = ('Wrench ellipsoid K (load frame: parallel to the base, at the load point)\n\n'
                f'centre w0 [N, N m]: {np.array2string(np.asarray(ell.center), precision=4)}\n\n'
                f'matrix E:\n{np.array2string(np.asarray(ell.matrix), precision=4)}\n\n'
                f'load point (platform frame) [m]: {np.array2string(np.asarray(ell.load_point))}')
        rec.log('wrench/ellipsoid', rr.TextDocument(text), static=True)
        if constraint is not None:
            rec.log('constraint', rr.TextDocument(
                f"{type(constraint).__name__}, parameters {', '.join(constraint.param_names)}"),
                static=True)
            if isinstance(constraint, SphereConstraint):
                rec.log('world/constraint/sphere',
                        rr.Ellipsoids3D(half_sizes=[[constraint.radius] * 3],
                                        centers=[constraint.center],
                                        colors=(200, 200, 200, 60), line_radii=0.0003),
                        static=True)
        for name, color in (('min', (200, 0, 0)), ('max', (200, 0, 0))):
            rec.log(f'plots/tension/limits/{name}', rr.SeriesLines(colors=color, widths=1.0),
                    static=True)
        for i in range(N_CABLES):
            rec.log(f'plots/cable_length/cable_{i + 1}', rr.SeriesLines(names=f'cable {i + 1}'),
                    static=True)

    def _log_scene(self, collision: CollisionModel) -> None:
        """Log the obstacles (static, base frame) and the platform body (platform frame)."""
        rec = self.rec
        rec.log('world/obstacles', rr.Clear(recursive=True), static=True)
        for ob in collision.obstacles:
            quat = rr.Quaternion(xyzw=matrix_to_quaternion(ob.rotation))
            entity = f'world/obstacles/{ob.name}'
            if ob.shape_type == 'box':
                shape = rr.Boxes3D(half_sizes=[0.5 * ob.size], centers=[ob.position],
                                   quaternions=[quat], colors=_OBSTACLE_COLOUR, labels=[ob.name])
            elif ob.shape_type == 'sphere':
                shape = rr.Ellipsoids3D(half_sizes=[[ob.radius] * 3], centers=[ob.position],
                                        colors=_OBSTACLE_COLOUR, labels=[ob.name])
            elif ob.shape_type == 'cylinder':
                shape = rr.Cylinders3D(lengths=[ob.length], radii=[ob.radius],
                                       centers=[ob.position], quaternions=[quat],
                                       colors=_OBSTACLE_COLOUR, labels=[ob.name])
            elif ob.shape_type == 'halfspace':
                square = frame_along(ob.rotation @ ob.normal)
                half = 0.5 * HALFSPACE_SIDE
                corners = ob.position + np.array([[-half, -half, 0], [half, -half, 0],
                                                  [half, half, 0], [-half, half, 0]]) @ square.T
                shape = rr.Mesh3D(vertex_positions=corners,
                                  triangle_indices=[[0, 1, 2], [0, 2, 3]],
                                  albedo_factor=_OBSTACLE_COLOUR)
            else:
                vertices = ob.position + ob.mesh.vertices @ ob.rotation.T
                shape = rr.Mesh3D(vertex_positions=vertices, triangle_indices=ob.mesh.triangles,
                                  albedo_factor=_OBSTACLE_COLOUR)
            rec.log(entity, shape, static=True)
        if collision.platform.shape_type != 'none':
            rec.log('world/platform/body', rr.Mesh3D(
                vertex_positions=collision.platform.vertices(),
                triangle_indices=collision.platform.triangles(),
                albedo_factor=(60, 60, 70, 200)), static=True)

    # -- one plan ----------------------------------------------------------------------------
    def log_plan(self, robot: HexapodRobot, path: CablePath, atlas: dict | None = None,
                 constraint: Any = None, replay: Replay | None = None,
                 collision: CollisionModel | None = None) -> None:
        """
        Log a found path after earlier plans: the path, the atlas, the motion and its series.

        ``replay``: the checked trajectory (trajectory_check.Replay) -- the platform moves on
        the ``time`` timeline at its knots, with the cable speeds and the tensions in motion
        (f, f -/+ v) beside the quasi-static envelope (f0 -/+ v).  Without it the path's samples
        are the frames, the path parameter s the time axis and the tensions quasi-static.  With
        a collision model, the cables coloured by clearance too.
        """
        rec = self.rec
        motion = _Motion.of_replay(replay) if replay is not None else _Motion.of_path(path)
        times = motion.times - motion.times[0] + self.time_offset
        samples = self.sample_offset + np.arange(len(times))

        # atlas and path, at the start of the plan
        rec.set_time('time', duration=float(times[0]))
        rec.set_time('sample', sequence=int(samples[0]))
        rec.log('world/path', rr.LineStrips3D([path.positions], colors=(20, 160, 20),
                                              radii=0.0015))
        if atlas is not None:
            self._log_atlas(atlas, constraint)

        # the motion: platform pose, cables, load point
        pos, rot = motion.positions, motion.rotations
        quat = matrix_to_quaternion(rot)
        frames = np.unique(np.linspace(0, len(times) - 1, min(len(times), MAX_FRAMES)).astype(int))
        tension = np.minimum(motion.tension_min - robot.tension_min,
                             robot.tension_max - motion.tension_max)
        colors = margin_colors(tension,
                               0.25 * float(np.min(robot.tension_max - robot.tension_min)))
        tips = pos[:, None, :] + np.einsum('nij,kj->nki', rot, robot.platform_anchors)
        load = pos + rot @ np.asarray(robot.ellipsoid.load_point)
        clearance = (None if collision is None
                     else collision.cable_margins(pos[frames], rot[frames]))
        w0 = np.asarray(robot.ellipsoid.center[:3]) * self.force_scale
        for k in frames:
            rec.set_time('time', duration=float(times[k]))
            rec.set_time('sample', sequence=int(samples[k]))
            rec.log('world/platform', rr.Transform3D(translation=pos[k],
                                                     quaternion=rr.Quaternion(xyzw=quat[k])))
            strips = np.stack([robot.base_anchors, tips[k]], axis=1)
            rec.log('world/cables', rr.LineStrips3D(strips, colors=colors[k], radii=0.0015,
                                                    labels=[f'{m:.3f} N' for m in tension[k]]))
            if clearance is not None:
                near = clearance[np.searchsorted(frames, k)]
                rec.log('world/cable_clearance', rr.LineStrips3D(
                    strips, colors=margin_colors(near, CLEARANCE_SCALE), radii=0.002,
                    labels=[f'{1e3 * m:.1f} mm' for m in near]))
            rec.log('world/wrench', rr.Transform3D(translation=load[k]))
            rec.log('world/wrench/w0', rr.Arrows3D(vectors=[w0], colors=(160, 60, 200)))

        # time series (columns: one call per series)
        index = [rr.TimeColumn('time', duration=times), rr.TimeColumn('sample', sequence=samples)]
        for i in range(N_CABLES):
            for entity, arr in motion.series(i):
                rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=arr))
        ends = [rr.TimeColumn('time', duration=times[[0, -1]]),
                rr.TimeColumn('sample', sequence=samples[[0, -1]])]
        rec.send_columns('plots/tension/limits/min', indexes=ends,
                         columns=rr.Scalars.columns(
                             scalars=[float(np.min(robot.tension_min))] * 2))
        rec.send_columns('plots/tension/limits/max', indexes=ends,
                         columns=rr.Scalars.columns(
                             scalars=[float(np.max(robot.tension_max))] * 2))
        self.time_offset = float(times[-1])
        self.sample_offset = int(samples[-1]) + 1
        self.plans += 1

    def _log_atlas(self, atlas: dict, constraint: Any) -> None:
        params = np.asarray(atlas.get('params', []), float)
        if params.size == 0:
            return
        expanded = np.asarray(atlas.get('expanded', [False] * len(params)), bool)
        border = np.asarray(atlas.get('border', [False] * len(params)), bool)
        colors = np.where(expanded[:, None], _EXPANDED, np.where(border[:, None], _BORDER, _OPEN))
        colors = colors.astype(np.uint8)
        edges = np.asarray(atlas.get('edges', []), int).reshape(-1, 2)
        rec = self.rec
        if constraint is not None:
            positions = np.array([constraint.pose(lam)[0] for lam in params])
            rec.log('world/atlas/centres', rr.Points3D(positions, colors=colors, radii=0.002))
            if len(edges):
                rec.log('world/atlas/edges', rr.LineStrips3D(positions[edges], radii=0.0005,
                                                             colors=(120, 120, 200)))
        plane = (params[:, :2] if params.shape[1] >= 2
                 else np.c_[params[:, :1], np.zeros(len(params))])
        rec.log('atlas/params/centres', rr.Points2D(plane, colors=colors, radii=0.01))
        if len(edges):
            seg = plane[edges]
            short = np.all(np.abs(seg[:, 0] - seg[:, 1]) < np.pi, axis=1)  # skip periodic wraps
            rec.log('atlas/params/edges', rr.LineStrips2D(seg[short], radii=0.003,
                                                          colors=(120, 120, 200)))
