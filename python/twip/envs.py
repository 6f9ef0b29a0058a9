"""Gymnasium environments of the TWIP: ``twip/Balance-v0``, one robot (``BalanceEnv``) or N
stepped together in Rust (``BalanceVectorEnv``).

The default robot is the paper's plant (Table 1) commanded at 200 Hz: an env step is one
control period of 5 ms, the plant integrated by RK4 at dt = 1 ms with the torque held, no
delay, motors limited to ±10 N·m. ``scenario=`` takes a twip scenario (a TOML path or text)
instead: its plant, disturbances, ``[sampling]`` (period, delay), ``[actuator]`` (limit,
torque–speed envelope) and ``[sensor]`` (noise, bias, quantisation) apply, and the env step is
its period.

- Action: the two wheel torques in [−1, 1]², scaled to ±``torque_limit`` N·m (the scenario's
  limit, 10 N·m by default) and held over the step.
- Observation: the state (x1 position [m], x2 speed [m/s], x3 pitch [rad], x4 pitch rate
  [rad/s], x5 yaw [rad], x6 yaw rate [rad/s]), float64 or float32 (``dtype=``); with
  ``observe="sensors"`` the three readings (x1, x3, x5) through the sensor model instead.
- Reset: x1, x3, x5 drawn uniformly within ±(0.1 m, 0.2 rad, 0.3 rad), the paper's x0, the
  rates zero.
- Reward, in [0, 1]: 1 − min(1, (x3/(π/2))² + 0.1·x1² + 0.1·x5² + 0.01·(x2² + x4² + x6²)
  + 0.001·|a|²), a the action in [−1, 1]²; 0 on the step that ends the episode by a fall.
- Termination: |pitch| ≥ π/2 or a state that is no longer finite. Truncation at
  ``max_episode_steps`` (2000 = 10 s at 200 Hz).
- ``randomize={"m_b": 0.1, ...}`` scales each named Table 1 parameter by a factor drawn
  uniformly in [1 − w, 1 + w] per episode, from the episode's seed; ``"delay": D`` draws the
  delay uniformly over the whole steps of dt in [0, D] seconds (at most the period);
  ``"noise": w`` scales the scenario's sensor noise σ by 1 + w·U(−1, 1).
  ``reset(options={"params": {"m_b": 50.0, "delay": 0.004, "noise": [0, 1e-3, 5e-4]}})``
  sets exact values for one episode. ``info`` of ``reset`` reports the factors (and the delay
  and noise when they were set). The sensor
  noise of an episode comes from its own stream, drawn from the same seed.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from twip._twip import Error, Robots

#: The default robot: the paper's plant (Table 1, the defaults), 200 Hz, no delay, 10 N·m.
DEFAULT_SCENARIO = """\
name = "balance"
controllers = ["state_feedback"]

[simulation]
dt = 0.001
t_end = 10.0
x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]

[sampling]
period = 0.005
delay = 0.0

[actuator]
torque_limit = 10.0
"""

#: The observation space's bound on every entry (finite, so that checkers do not warn; a
#: state that is no longer finite is reported as ±this, and ends the episode).
BOUND = float(np.finfo(np.float32).max)

#: The largest |x1|, |x3|, |x5| of a reset state: the paper's x0.
RESET_BOUND = np.array([0.1, 0.0, 0.2, 0.0, 0.3, 0.0])

PARAMETERS = ("d", "m_b", "m_w", "l", "r", "i1", "i2", "i3", "j", "j_v", "g")


def _episode(rng: np.random.Generator, robots: Robots, nominal: dict[str, float],
             randomize: dict[str, Any], options: dict | None) -> dict[str, Any]:
    """The draws of one episode from ``rng``, always the same ones in the same order (so that
    the same seed gives the same episode): x0, the parameter factors, the delay, the noise
    factor, the sensor stream. Returns the keyword arguments of ``Robots.reset``."""
    draws = rng.uniform(-1.0, 1.0, size=19)
    x0 = RESET_BOUND * draws[:6]
    spreads = randomize.get("_spreads")
    if spreads is None:
        spreads = np.array([randomize.get(name, 0.0) for name in PARAMETERS])
    factors = 1.0 + spreads * draws[6:17]
    # The sensor stream: 63 random bits of the same generator.
    stream = int(rng.bit_generator.random_raw()) >> 1
    kwargs: dict[str, Any] = {"x0": x0, "factors": factors, "stream": stream}
    if "delay" in randomize:  # uniform over the whole steps of dt in [0, max]
        steps = int(round(float(randomize["delay"]) / robots.dt))
        kwargs["delay"] = min(int((draws[17] + 1.0) / 2.0 * (steps + 1)), steps) * robots.dt
    if "noise" in randomize:
        kwargs["noise"] = list(np.asarray(robots.noise) * (1.0 + float(randomize["noise"]) * draws[18]))
    exact = dict((options or {}).get("params", {}))
    if "delay" in exact:
        kwargs["delay"] = float(exact.pop("delay"))
    if "noise" in exact:
        kwargs["noise"] = [float(v) for v in exact.pop("noise")]
    for name, value in exact.items():
        if name not in nominal:
            raise Error(f"params: unknown parameter {name!r}; expected one of {PARAMETERS}, delay or noise")
        factors[PARAMETERS.index(name)] = float(value) / nominal[name]
    return kwargs


#: The reward's weights on x1² .. x6².
_WEIGHTS = np.array([0.1, 0.01, 1.0 / (math.pi / 2) ** 2, 0.01, 0.1, 0.01])


def _reward(x: np.ndarray, action: np.ndarray, ended: np.ndarray) -> np.ndarray:
    """The bounded reward of the module docs, for states x (N, 6) and actions (N, 2)."""
    with np.errstate(over="ignore", invalid="ignore"):
        cost = (x * x) @ _WEIGHTS + 0.001 * (action * action).sum(axis=1)
    cost[~(cost <= 1.0)] = 1.0  # beyond 1 and NaN alike
    cost[ended] = 1.0
    return 1.0 - cost


def _check(scenario: str | None, observe: str, randomize: dict | None) -> tuple[str, dict]:
    if observe not in ("state", "sensors"):
        raise Error(f"observe: {observe!r}; expected 'state' or 'sensors'")
    randomize = {k: v for k, v in (randomize or {}).items() if k != "_spreads"}
    for name, w in randomize.items():
        if name == "delay":
            if not (float(w) >= 0.0):
                raise Error(f"randomize: delay = {w!r}; the largest delay [s] must be >= 0")
            continue
        if name not in PARAMETERS + ("noise",):
            raise Error(f"randomize: unknown parameter {name!r}; expected one of {PARAMETERS}")
        if not (0.0 <= float(w) < 1.0):
            raise Error(f"randomize: {name} = {w!r}; the spread must be in [0, 1)")
    # The spreads in PARAMETERS order, computed once (`_episode` reads them).
    randomize["_spreads"] = np.array([float(randomize.get(name, 0.0)) for name in PARAMETERS])
    return scenario or DEFAULT_SCENARIO, randomize


def _render(x: np.ndarray, width: int = 320, height: int = 240) -> np.ndarray:
    """The robot from the side (pitch, position) with a top view of its yaw, as RGB."""
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    ground = int(height * 0.8)
    img[ground:ground + 2, :] = (90, 90, 90)
    scale = 80.0  # pixels per metre
    cx = width / 2 + scale * float(np.clip(x[0], -1.8, 1.8))
    radius = 0.2032 * scale
    cy = ground - radius

    def line(x0: float, y0: float, x1: float, y1: float, colour, thick: int = 3) -> None:
        n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
        for t in np.linspace(0.0, 1.0, n):
            px, py = int(x0 + t * (x1 - x0)), int(y0 + t * (y1 - y0))
            img[max(py - thick, 0):py + thick, max(px - thick, 0):px + thick] = colour

    yy, xx = np.mgrid[0:height, 0:width]
    wheel = (xx - cx) ** 2 + (yy - cy) ** 2 <= radius**2
    img[wheel] = (60, 60, 60)
    pitch = float(x[2])
    line(cx, cy, cx + 1.0 * scale * math.sin(pitch), cy - 1.0 * scale * math.cos(pitch), (0, 114, 178))
    # Yaw, seen from above, in the top-left corner.
    ox, oy, r = 40.0, 40.0, 28.0
    yaw = float(x[4])
    line(ox, oy, ox + r * math.cos(yaw), oy - r * math.sin(yaw), (213, 94, 0), 2)
    return img


class BalanceEnv(gym.Env):
    """One TWIP to balance (see the module docs)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, scenario: str | None = None, randomize: dict[str, float] | None = None,
                 observe: str = "state", dtype: Any = np.float64,
                 render_mode: str | None = None) -> None:
        text, self._randomize = _check(scenario, observe, randomize)
        if render_mode not in (None, "rgb_array"):
            raise Error(f"render_mode: {render_mode!r}; expected None or 'rgb_array'")
        self._robots = Robots(text, 1)
        self._observe = observe
        self._dtype = np.dtype(dtype)
        self.render_mode = render_mode
        self.torque_limit = self._robots.torque_limit or 10.0
        self._nominal = dict(self._robots.params)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._robots.period)}
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        size = 6 if observe == "state" else 3
        self.observation_space = spaces.Box(-BOUND, BOUND, shape=(size,), dtype=self._dtype)
        self._x = np.zeros(6)

    def _obs(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        v = np.asarray(x if self._observe == "state" else y, dtype=np.float64)
        if not (np.abs(v) <= BOUND).all():
            v = np.clip(np.nan_to_num(v, nan=BOUND, posinf=BOUND, neginf=-BOUND), -BOUND, BOUND)
        return v.astype(self._dtype)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        kw = _episode(self.np_random, self._robots, self._nominal, self._randomize, options)
        y = self._robots.reset(0, **kw)
        self._x = kw["x0"]
        self._t = 0.0
        info = {"factors": kw["factors"], "t": 0.0}
        info.update({k: kw[k] for k in ("delay", "noise") if k in kw})
        return self._obs(kw["x0"], y), info

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(1, 2), -1.0, 1.0)
        x, y, fallen, finite = self._robots.step(a * self.torque_limit, self._observe == "sensors")
        ended = fallen | ~finite
        self._x = x[0]
        self._t += self._robots.period
        reward = float(_reward(x, a, ended)[0])
        obs = self._obs(x[0], y[0])
        return obs, reward, bool(ended[0]), False, {"t": self._t}

    def render(self):
        if self.render_mode == "rgb_array":
            return _render(self._x)
        return None


class BalanceVectorEnv(VectorEnv):
    """N TWIPs stepped in one call into Rust, eight at a time in SIMD lanes. Sub-environment i
    is seeded with seed + i and is then the single ``BalanceEnv`` seeded so, step for step.
    ``autoreset_mode``: ``AutoresetMode.NEXT_STEP`` (default: the step after an episode ends
    returns the reset observation, with reward 0 and neither flag) or ``SAME_STEP`` (the ending
    step returns the reset observation; ``info["final_obs"]``, ``info["final_info"]`` and
    ``info["_final_obs"]`` carry the last one)."""

    def __init__(self, num_envs: int = 1, scenario: str | None = None,
                 randomize: dict[str, float] | None = None, observe: str = "state",
                 dtype: Any = np.float64, max_episode_steps: int = 2000,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 render_mode: str | None = None) -> None:
        text, self._randomize = _check(scenario, observe, randomize)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise Error(f"autoreset_mode: {autoreset_mode!r}; expected next_step or same_step")
        self.metadata = {"autoreset_mode": self.autoreset_mode, "render_modes": []}
        self.num_envs = int(num_envs)
        self._robots = Robots(text, self.num_envs)
        self._observe = observe
        self._dtype = np.dtype(dtype)
        self.render_mode = render_mode
        self.torque_limit = self._robots.torque_limit or 10.0
        self._nominal = dict(self._robots.params)
        self.max_episode_steps = int(max_episode_steps)
        size = 6 if observe == "state" else 3
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.single_observation_space = spaces.Box(-BOUND, BOUND, shape=(size,), dtype=self._dtype)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._done = np.zeros(self.num_envs, dtype=bool)

    def _obs(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        v = np.asarray(x if self._observe == "state" else y, dtype=np.float64)
        if not (np.abs(v) <= BOUND).all():
            v = np.clip(np.nan_to_num(v, nan=BOUND, posinf=BOUND, neginf=-BOUND), -BOUND, BOUND)
        return v.astype(self._dtype)

    def _reset_one(self, i: int, options: dict | None) -> np.ndarray:
        kw = _episode(self._rngs[i], self._robots, self._nominal, self._randomize, options)
        y = self._robots.reset(i, **kw)
        self._steps[i] = 0
        return kw["x0"], y

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        xs, ys = zip(*(self._reset_one(i, options) for i in range(self.num_envs)))
        self._done[:] = False
        return self._obs(np.array(xs), np.array(ys)), {}

    def step(self, actions):
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
        x, y, fallen, finite = self._robots.step(a * self.torque_limit, self._observe == "sensors")
        self._steps += 1
        terminated = fallen | ~finite
        truncated = ~terminated & (self._steps >= self.max_episode_steps)
        reward = _reward(x, a, terminated)
        obs = self._obs(x, y)
        info: dict[str, Any] = {}
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            # The envs that ended at the previous step start again now.
            for i in np.flatnonzero(self._done):
                x0, y0 = self._reset_one(int(i), None)
                obs[i] = x0 if self._observe == "state" else y0
                reward[i] = 0.0
                terminated[i] = truncated[i] = False
            self._done = terminated | truncated
        else:
            ended = terminated | truncated
            if ended.any():
                final = np.empty(self.num_envs, dtype=object)
                for i in np.flatnonzero(ended):
                    final[i] = obs[i].copy()  # a copy: the row is overwritten by the reset
                info["final_obs"] = final
                info["_final_obs"] = ended.copy()
                info["final_info"] = {}
                for i in np.flatnonzero(ended):
                    x0, y0 = self._reset_one(int(i), None)
                    obs[i] = x0 if self._observe == "state" else y0
        return obs, reward, terminated, truncated, info
