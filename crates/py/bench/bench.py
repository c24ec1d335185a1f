"""Speed of ofuav from Python, medians of repeated runs in one process:

* controller updates per second from a Python loop (tuples in, the output object back);
* a landing (``data/scenarios/tracking.toml``, 18.4 s of flight) flown by ``ofuav.fly``;
* RotorPy's 20 s example flown in the same run when ``rotorpy`` is installed (``pip install
  rotorpy==2.1.3``: a Crazyflie on a 2 m circle with its SE3 controller at 100 Hz, as in its
  ``examples/basic_usage.py``).

    pip install ./crates/py            # release build: the numbers users get
    python crates/py/bench/bench.py    # from the repository's root
"""

import json
import pathlib
import statistics
import sys
import time

import ofuav

ROOT = pathlib.Path(__file__).resolve().parents[3]


def controller_rate(n=200_000, repeats=5):
    c = ofuav.Controller()
    q, omega, w, p = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.1, 0.0, 0.05), (0.1, 0.1, 1.0)
    rates = []
    for _ in range(repeats):
        c.reset()
        t0 = time.perf_counter()
        for _ in range(n):
            c.update(0.01, q, omega, w, p)
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def landing_s(repeats=21):
    path = str(ROOT / "data/scenarios/tracking.toml")
    sc = ofuav.load_scenario(path)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f = ofuav.fly(sc, log=False)
        times.append(time.perf_counter() - t0)
    assert f.landed_safely
    return statistics.median(times), f.summary["flight_time_s"]


def rotorpy_s(repeats=3):
    try:
        import numpy as np
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError as e:
        return None, str(e)
    times = []
    for _ in range(repeats):
        x0 = {
            "x": np.array([2.0, 0, 0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.ones(4) * 1788.53,
        }
        sim = Environment(
            vehicle=Multirotor(quad_params, initial_state=x0),
            controller=SE3Control(quad_params),
            trajectory=ThreeDCircularTraj(radius=np.array([2.0, 2.0, 0.0])),
            sim_rate=100,
        )
        t0 = time.perf_counter()
        sim.run(t_final=20, use_mocap=False, terminate=False, plot=False, animate_bool=False,
                verbose=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), None


def main():
    rate = controller_rate()
    fly_s, flight_s = landing_s()
    rp_s, why = rotorpy_s()
    out = {
        "build": ofuav.BUILD,
        "controller_updates_per_s": round(rate),
        "landing_wall_s": fly_s,
        "landing_flight_s": flight_s,
        "landing_real_time_factor": flight_s / fly_s,
        "rotorpy_20s_wall_s": rp_s,
        "ratio_rotorpy_over_ofuav": None if rp_s is None else rp_s / fly_s,
    }
    print(f"controller: {rate:,.0f} updates/s from a Python loop")
    print(f"landing: {flight_s:.1f} s of flight in {1e3 * fly_s:.2f} ms ({flight_s / fly_s:,.0f}x real time)")
    if rp_s is None:
        print(f"rotorpy: not measured ({why})")
    else:
        print(f"rotorpy: its 20 s example in {rp_s:.2f} s; ofuav's landing {rp_s / fly_s:,.0f}x faster")
    json.dump(out, sys.stdout if len(sys.argv) < 2 else open(sys.argv[1], "w"), indent=2)
    print()


if __name__ == "__main__":
    main()
