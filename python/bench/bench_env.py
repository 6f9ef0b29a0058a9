"""ns per env-step of twip's vector env (stepped in Rust) against the same physics in numpy
(`numpy_env.py`) and against gymnasium's CartPole native vector env (one Euler step of four
states in numpy: far less physics, the cost of an env step itself), N = 1, 64 and 1024
robots, random actions, one thread:

    RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python python/bench/bench_env.py

Falls are reset in both (twip by its autoreset, numpy by putting the fallen robots back).
"python share" is the part of twip's step spent outside Rust (Python's per-call overhead:
the env's wrapper, argument conversion), from the core's own clock (`Balance.busy`)."""

import os
import sys
import time

import gymnasium as gym
import numpy as np

import twip  # noqa: F401  (registers twip/Balance-v0)

sys.path.insert(0, os.path.dirname(__file__))
from numpy_env import NumpyRobots  # noqa: E402


def per_step(step, n, reps=5, steps=200):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for k in range(steps):
            step(k)
        times.append((time.perf_counter() - t0) / (steps * n))
    return float(np.median(times)) * 1e9


def main():
    rng = np.random.default_rng(0)
    print(f"{'envs':>6} {'twip ns/env-step':>18} {'python share':>13} {'numpy ns/env-step':>18} "
          f"{'ratio':>7} {'CartPole ns/env-step':>21} {'twip/CartPole':>14}")
    for n in (1, 64, 1024):
        acts = rng.uniform(-1, 1, size=(64, n, 2))
        venv = gym.make_vec("twip/Balance-v0", num_envs=n, vectorization_mode="vector_entry_point")
        venv.reset(seed=0)
        core = venv.unwrapped._core if hasattr(venv, "unwrapped") else venv._core
        busy = core.busy
        t0 = time.perf_counter()
        ours = per_step(lambda k: venv.step(acts[k % 64]), n)
        share = 1.0 - (core.busy - busy) / (time.perf_counter() - t0)
        ref = NumpyRobots(n)
        x0 = np.tile([0.05, 0.0, 0.1, 0.0, 0.1, 0.0], (n, 1))
        ref.x = x0.copy()

        def numpy_step(k):
            _, fallen = ref.step(acts[k % 64])
            ref.x[fallen] = x0[fallen]

        theirs = per_step(numpy_step, n)
        cart = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
        cart.reset(seed=0)
        pushes = rng.integers(0, 2, size=(64, n))
        pole = per_step(lambda k: cart.step(pushes[k % 64]), n)
        print(f"{n:>6} {ours:>18.0f} {share:>12.1%} {theirs:>18.0f} {theirs / ours:>6.1f}x "
              f"{pole:>21.0f} {ours / pole:>13.2f}x")


if __name__ == "__main__":
    main()
