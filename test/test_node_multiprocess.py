"""
The node and its client as separate processes (LOCALHOST discovery, a unique ROS_DOMAIN_ID).

Processes: the node (console script ``cable-hexapod-planner-node``), a recorder subscribed to
the winch topics (``python -c``), and the client script ``cable-hexapod-plan``.  Every process
is stopped in a ``finally`` block.
"""
import json
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.orientation import quaternion_to_matrix
from conftest import ros_multiprocess_env
import numpy as np

BIN = Path(sys.executable).parent
NODE_SCRIPT = BIN / 'cable-hexapod-planner-node'
CLIENT_SCRIPT = BIN / 'cable-hexapod-plan'
ROBOT2 = shipped_config_path('robot2_sphere')
MAX_SPEED, MAX_ACCELERATION = 0.5, 2.0


RECORDER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from nav_msgs.msg import Path
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory
    from cable_hexapod_planner.ros import conversions as conv

    out, expected, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node('recorder')
    got = {'trajectories': [], 'paths': [], 'commands': []}
    def on_trajectory(msg):
        arrays = conv.joint_trajectory_to_arrays(msg)
        got['trajectories'].append({k: (v.tolist() if hasattr(v, 'tolist') else v)
                                    for k, v in arrays.items()})
    def on_path(msg):
        got['paths'].append(conv.path_msg_to_arrays(msg)[0].tolist())
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(JointTrajectory, '/winch_controller/joint_trajectory',
                             on_trajectory, 10)
    node.create_subscription(Path, '/cable_hexapod_planner/path', on_path, latched)
    node.create_subscription(Float64MultiArray, '/winch_controller/commands',
                             lambda m: got['commands'].append(list(m.data)), 1000)
    deadline = time.monotonic() + timeout
    while node.count_publishers('/winch_controller/joint_trajectory') == 0:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > deadline:
            sys.exit('no trajectory publisher')
    print('READY', flush=True)
    while len(got['trajectories']) < expected and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    def streamed_to_the_end():
        final = got['trajectories'][-1]['positions'][-1] if got['trajectories'] else None
        return bool(got['commands']) and final is not None and got['commands'][-1] == final
    settle = time.monotonic() + 30.0         # the rest of the streamed commands
    while not streamed_to_the_end() and time.monotonic() < settle:
        rclpy.spin_once(node, timeout_sec=0.05)
    with open(out, 'w') as f:
        json.dump(got, f)
    node.destroy_node()
    rclpy.try_shutdown()
""")


def stop(proc, timeout=15.0):
    """SIGINT (clean ROS shutdown), then kill; the exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
    return proc.wait()


def wait_for_line(proc, word, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if word in line:
            return True
        if not line and proc.poll() is not None:
            return False
    return False


def run_client(env, *args, timeout=90):
    return subprocess.run([str(CLIENT_SCRIPT), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def start_client(started, env, *args):
    proc = subprocess.Popen([str(CLIENT_SCRIPT), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    started.append(proc)
    return proc


def finish(proc, timeout=90):
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out, err


def check_controller_rules(traj):
    times = np.array(traj['times'])
    assert traj['joint_names'] == [f'winch_{i}' for i in range(1, 7)]
    assert tuple(traj['stamp']) == (0, 0)
    assert times[0] > 0 and np.all(np.diff(times) > 0)
    positions, velocities = np.array(traj['positions']), np.array(traj['velocities'])
    assert positions.shape == velocities.shape == (len(times), 6)
    assert np.all(velocities[-1] == 0) and np.all(velocities[0] == 0)
    assert np.all(np.isfinite(positions)) and np.all(np.isfinite(velocities))
    # chords between points stay within the speed limit (the spline is checked exactly in-node)
    chord = np.abs(np.diff(positions, axis=0)) / np.diff(times)[:, None]
    assert chord.max() <= MAX_SPEED * (1 + 1e-9)
    assert np.abs(velocities).max() <= MAX_SPEED * (1 + 1e-9)


def test_node_client_and_winch_subscriber(tmp_path):
    env = ros_multiprocess_env()
    cfg = load_config(ROBOT2)
    node_log = open(tmp_path / 'node.log', 'w')
    node = subprocess.Popen(
        [str(NODE_SCRIPT), '--ros-args', '--params-file', str(ROBOT2),
         '-p', 'trajectory.stream_rate:=50.0', '-p', f'trajectory.max_speed:={MAX_SPEED}',
         '-p', f'trajectory.max_acceleration:={MAX_ACCELERATION}'],
        env=env, stdout=node_log, stderr=subprocess.STDOUT)
    recorder = None
    clients = []
    out = tmp_path / 'recorded.json'
    try:
        recorder = subprocess.Popen([sys.executable, '-c', RECORDER, str(out), '2', '90'], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert wait_for_line(recorder, 'READY', 60.0), 'the recorder never saw the node'
        first = run_client(env, '--start', 'q1', '--goal', 'q2', '--json', '--wait', '30')
        assert first.returncode == 0, first.stdout + first.stderr
        second = run_client(env, '--goal', 'q3', '--json', '--wait', '30')  # empty start
        assert second.returncode == 0, second.stdout + second.stderr
        recorder.wait(60)
        assert recorder.returncode == 0, recorder.stdout.read()
        got = json.loads(out.read_text())
        answers = [json.loads(first.stdout), json.loads(second.stdout)]
        assert len(got['trajectories']) == 2
        for answer, traj in zip(answers, got['trajectories']):
            assert answer['status'] == 'found'
            assert float(answer['values']['min_tension_margin']) > 0
            check_controller_rules(traj)
            # positions are the inverse kinematics of the returned path's poses
            poses = answer['poses']
            p = np.array([pose['position'] for pose in poses])
            q = np.array([pose['orientation'] for pose in poses])
            lengths = evaluate(cfg.robot, p, quaternion_to_matrix(q)).lengths
            assert len(traj['positions']) == len(poses)
            np.testing.assert_allclose(traj['positions'], lengths, atol=1e-9)
        # the second leg starts where the first ended (empty start)
        np.testing.assert_allclose(answers[1]['poses'][0]['position'],
                                   answers[0]['poses'][-1]['position'], atol=1e-12)
        # the latched path is the last plan; streamed commands are six lengths
        np.testing.assert_allclose(got['paths'][-1],
                                   [pose['position'] for pose in answers[1]['poses']])
        assert got['commands'] and all(len(c) == 6 for c in got['commands'])
        np.testing.assert_allclose(got['commands'][-1], got['trajectories'][-1]['positions'][-1],
                                   atol=1e-12)

        # exit codes of the client (planning.status.ExitCode): 2 for a request the node refuses
        # as bad input, no service or bad arguments, 3 for no answer in time; the three that
        # plan nothing run side by side
        parallel = {
            'off': start_client(clients, env, '--start', 'q1', '--goal', 'pose', '0', '0', '0.3',
                                '0', '0', '0', '1', '--wait', '30'),
            'missing': start_client(clients, env, '--goal', 'q2', '--service',
                                    '/nobody/plan_path', '--wait', '1'),
            'bad': start_client(clients, env, '--goal', 'q9', '--wait', '30'),
        }
        done = {name: finish(proc) for name, proc in parallel.items()}
        code, out_text, err_text = done['off']
        assert code == 2 and 'goal_off_constraint' in out_text, out_text + err_text
        code, _, err_text = done['missing']
        assert code == 2 and 'no service' in err_text, err_text
        code, _, err_text = done['bad']
        assert code == 2 and 'q9' in err_text, err_text
        late = run_client(env, '--start', 'q3', '--goal', 'q1', '--timeout', '0', '--wait', '30')
        assert late.returncode == 3 and 'cancelled' in late.stderr, late.stderr
        again = run_client(env, '--start', 'q1', '--goal', 'q3', '--wait', '30')
        assert again.returncode == 0 and 'status: found' in again.stdout, (again.stdout
                                                                           + again.stderr)
    finally:
        for proc in clients:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        if recorder is not None:
            stop(recorder)
        code = stop(node)
        node_log.close()
    assert code == 0, (tmp_path / 'node.log').read_text()  # clean shutdown on SIGINT


def test_main_job_plans_the_prototype_motion(tmp_path):
    """The main job: node subprocess, q1 -> q2 -> q3 through the service, a table and an .rrd."""
    from rerun.chunk import RrdReader

    rrd = tmp_path / 'main.rrd'
    job = subprocess.Popen([sys.executable, '-m', 'cable_hexapod_planner.ros.main_job',
                            '--rrd', str(rrd)],
                           env=ros_multiprocess_env(), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        out, err = job.communicate(timeout=180)
    finally:
        if job.poll() is None:
            job.send_signal(signal.SIGINT)  # the job stops its node on the way out
            try:
                job.wait(30)
            except subprocess.TimeoutExpired:
                job.kill()
                job.wait()
    assert job.returncode == 0, out + err
    lines = out.splitlines()
    header = next(k for k, line in enumerate(lines) if line.startswith('leg'))
    for word in ('status', 'seconds', 'charts', 'cost', 'min tension margin'):
        assert word in lines[header]
    rows = lines[header + 1:header + 3]
    assert [r.split()[:4] for r in rows] == [['q1', '->', 'q2', 'found'],
                                             ['q2', '->', 'q3', 'found']]
    entities = {chunk.entity_path for chunk in RrdReader(rrd).stream()}
    assert {'/world/platform', '/world/cables', '/world/atlas/centres', '/world/wrench/ellipsoid',
            '/plots/tension/cable_1/min', '/plots/cable_length/cable_6'} <= entities


def test_a_burst_of_100_requests_from_four_processes_is_all_answered(tmp_path):
    """
    Four client processes send 25 requests each at once: 100 answers, none lost.

    One plan runs at a time: a request that arrives while it runs is answered ``busy`` at once
    (no queue), so every answer is found or busy, and at least one is found.
    """
    env = ros_multiprocess_env()
    node_log = open(tmp_path / 'node.log', 'w')
    node = subprocess.Popen([str(NODE_SCRIPT), '--ros-args', '--params-file', str(ROBOT2)],
                            env=env, stdout=node_log, stderr=subprocess.STDOUT)
    clients = []
    try:
        warm = run_client(env, '--start', 'q1', '--goal', 'q2', '--wait', '60')
        assert warm.returncode == 0, warm.stdout + warm.stderr
        for _ in range(4):
            start_client(clients, env, '--start', 'q2', '--goal', 'q1', '--repeat', '25',
                         '--json', '--wait', '30', '--timeout', '120')
        answers = []
        for proc in clients:
            code, out, err = finish(proc, timeout=180)
            assert code in (0, 1), err
            answers += [json.loads(line) for line in out.splitlines() if line.strip()]
        assert len(answers) == 100
        statuses = [a['status'] for a in answers]
        assert set(statuses) <= {'found', 'busy'}, statuses
        assert statuses.count('found') >= 1
        assert all(bool(a['poses']) == (a['status'] == 'found') for a in answers)
    finally:
        for proc in clients:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        code = stop(node)
        node_log.close()
    assert code == 0, (tmp_path / 'node.log').read_text()
