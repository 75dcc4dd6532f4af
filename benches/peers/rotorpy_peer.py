"""RotorPy peer for tools/bench: a Crazyflie quadrotor with RotorPy's SE3 controller flying
from hover at the origin to a point 1 m away (HoverTraj at (1, -0.5, 1)), 1 kHz, like our
in-process ClosedLoop (cascaded controller, crazyflie21-brushed) and our master.

    python rotorpy_peer.py SECONDS REPEATS

Prints `BENCH rotorpy-... median_ns=...` lines (ns per 1 ms step) the way the Rust
benchmarks do. Two loops are timed:
  - simulate: rotorpy.simulate.simulate as rotorpy.environments.Environment runs it (vehicle
    step with scipy solve_ivp, controller, trajectory, default IMU + mocap + null estimator);
  - minimal: only vehicle.step (solve_ivp RK45 over the step) and controller.update, the
    least RotorPy does per step.
"""
import sys
import time

import numpy as np
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.vehicles.crazyflie_params import quad_params
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.trajectories.hover_traj import HoverTraj
from rotorpy.simulate import simulate
from rotorpy.world import World
from rotorpy.wind.default_winds import NoWind
from rotorpy.sensors.imu import Imu
from rotorpy.sensors.external_mocap import MotionCapture
from rotorpy.estimators.nullestimator import NullEstimator

T_STEP = 1e-3


def initial_state():
    return {'x': np.zeros(3), 'v': np.zeros(3), 'q': np.array([0, 0, 0, 1.0]),
            'w': np.zeros(3), 'wind': np.zeros(3),
            'rotor_speeds': np.array([1788.53] * 4)}


def run_simulate(seconds):
    vehicle = Multirotor(quad_params, initial_state=initial_state())
    controller = SE3Control(quad_params)
    trajectory = HoverTraj(x0=np.array([1.0, -0.5, 1.0]))
    rate = 1.0 / T_STEP
    mocap_params = {'pos_noise_density': 0.0005 * np.ones(3), 'vel_noise_density': 0.0010 * np.ones(3),
                    'att_noise_density': 0.0005 * np.ones(3), 'rate_noise_density': 0.0005 * np.ones(3),
                    'vel_artifact_max': 5, 'vel_artifact_prob': 0.001,
                    'rate_artifact_max': 1, 'rate_artifact_prob': 0.0002}
    world = World.empty((-5, 5, -5, 5, -5, 5))
    t0 = time.perf_counter()
    out = simulate(world, initial_state(), vehicle, controller, trajectory, NoWind(),
                   Imu(p_BS=np.zeros(3), R_BS=np.eye(3), sampling_rate=rate),
                   MotionCapture(sampling_rate=rate, mocap_params=mocap_params, with_artifacts=False),
                   NullEstimator(), seconds, T_STEP, 0.25, use_mocap=False, terminate=False)
    wall = time.perf_counter() - t0
    steps = len(out[0]) - 1
    return wall / steps * 1e9, out[1]['x'][-1]


def run_minimal(seconds):
    vehicle = Multirotor(quad_params, initial_state=initial_state())
    controller = SE3Control(quad_params)
    trajectory = HoverTraj(x0=np.array([1.0, -0.5, 1.0]))
    state = initial_state()
    n = int(round(seconds / T_STEP))
    t0 = time.perf_counter()
    t = 0.0
    for k in range(n):
        control = controller.update(t, state, trajectory.update(t))
        state = vehicle.step(state, control, T_STEP)
        t = (k + 1) * T_STEP
    wall = time.perf_counter() - t0
    return wall / n * 1e9, state['x']


def report(name, samples):
    s = np.array(samples)
    print("%-48s %10.2f us  [p25 %.2f .. p75 %.2f us, n=%d]  %.3e /s" % (
        name, np.median(s) / 1e3, np.percentile(s, 25) / 1e3, np.percentile(s, 75) / 1e3, len(s),
        1e9 / np.median(s)))
    print("BENCH %s median_ns=%.3f p25_ns=%.3f p75_ns=%.3f" % (
        name, np.median(s), np.percentile(s, 25), np.percentile(s, 75)))


if __name__ == "__main__":
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    sim, minimal = [], []
    for _ in range(repeats):
        ns, x = run_simulate(seconds)
        sim.append(ns)
        ns, x2 = run_minimal(seconds)
        minimal.append(ns)
    print("rotorpy: final position (simulate) %s, (minimal) %s after %.1f s" % (
        np.round(x, 3), np.round(x2, 3), seconds))
    report("rotorpy: simulate() per 1 ms step", sim)
    report("rotorpy: vehicle.step+controller per 1 ms", minimal)
