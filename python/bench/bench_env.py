"""ns per env-step of twip's vector env (stepped in Rust) against the same physics in numpy
(`numpy_env.py`) and against gymnasium's CartPole native vector env (one Euler step of four
states in numpy: far less physics, the cost of an env step itself), N = 1, 64 and 1024
robots, random actions, one thread:

    RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python python/bench/bench_env.py

Falls are reset in both (twip by its autoreset, numpy by putting the fallen robots back).
"python share" is the part of twip's step spent outside Rust (Python's per-call overhead:
the env's wrapper, argument conversion), from the core's own clock (`Balance.busy`). The
three are timed in turn, nine times, and each ratio is the median of the nine rounds' ratios
(this machine's speed drifts over minutes)."""

import os
import sys
import time

import gymnasium as gym
import numpy as np

import twip  # registers twip/Balance-v0

sys.path.insert(0, os.path.dirname(__file__))
from numpy_env import NumpyRobots  # noqa: E402


def block(step, n, steps=200):
    """ns per env-step of `steps` calls of step(k) over n envs."""
    t0 = time.perf_counter()
    for k in range(steps):
        step(k)
    return (time.perf_counter() - t0) / (steps * n) * 1e9


def main(reps=9):
    rng = np.random.default_rng(0)
    print(f"twip lanes: {twip.LANE_ISA}; numpy {np.__version__}, gymnasium {gym.__version__}")
    print(f"{'envs':>6} {'twip ns/env-step':>18} {'python share':>13} {'numpy ns/env-step':>18} "
          f"{'ratio':>7} {'CartPole ns/env-step':>21} {'twip/CartPole':>14}")
    for n in (1, 64, 1024):
        acts = rng.uniform(-1, 1, size=(64, n, 2))
        venv = gym.make_vec("twip/Balance-v0", num_envs=n, vectorization_mode="vector_entry_point")
        venv.reset(seed=0)
        core = venv.unwrapped._core if hasattr(venv, "unwrapped") else venv._core
        ref = NumpyRobots(n)
        x0 = np.tile([0.05, 0.0, 0.1, 0.0, 0.1, 0.0], (n, 1))
        ref.x = x0.copy()

        def numpy_step(k):
            _, fallen = ref.step(acts[k % 64])
            ref.x[fallen] = x0[fallen]

        cart = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
        cart.reset(seed=0)
        pushes = rng.integers(0, 2, size=(64, n))
        # A block of each first, untimed: the first steps of an env are slow (its first
        # calls set things up), and counted in they made the python share at one env read
        # 90 % instead of about half.
        block(lambda k: venv.step(acts[k % 64]), n)
        block(numpy_step, n)
        block(lambda k: cart.step(pushes[k % 64]), n)
        # The three in turn, `reps` times: each rep's ratios come from blocks a fraction of
        # a second apart, so the machine's drift over minutes stays out of them; the table
        # gives the median time of each and the median of the reps' ratios.
        ours, theirs, pole, busy_s, wall_s = [], [], [], 0.0, 0.0
        for _ in range(reps):
            busy, t0 = core.busy, time.perf_counter()
            ours.append(block(lambda k: venv.step(acts[k % 64]), n))
            busy_s += core.busy - busy
            wall_s += time.perf_counter() - t0
            theirs.append(block(numpy_step, n))
            pole.append(block(lambda k: cart.step(pushes[k % 64]), n))
        ratio = np.median([b / a for a, b in zip(ours, theirs)])
        cost = np.median([a / c for a, c in zip(ours, pole)])
        print(f"{n:>6} {np.median(ours):>18.0f} {1.0 - busy_s / wall_s:>12.1%} "
              f"{np.median(theirs):>18.0f} {ratio:>6.1f}x {np.median(pole):>21.0f} {cost:>13.2f}x")


if __name__ == "__main__":
    main()
