"""Gymnasium environments of the TWIP: ``twip/Balance-v0``, one robot (``BalanceEnv``) or N
stepped together in Rust (``BalanceVectorEnv``).

The default robot is the paper's plant (Table 1) commanded at 200 Hz: an env step is one
control period of 5 ms, the plant integrated by RK4 at dt = 1 ms with the torque held, no
delay, motors limited to ±10 N·m. ``scenario=`` takes a twip scenario (a path, or ``twip.from_toml(text)``)
instead: its plant, disturbances, ``[sampling]`` (period, delay), ``[actuator]`` (limit,
torque–speed envelope) and ``[sensor]`` (noise, bias, quantisation) apply, and the env step is
its period.

- Action: the two wheels' commands, held over the step. For the torque kind (the default)
  the torques in [−1, 1]², scaled to ±``torque_limit`` N·m (the scenario's limit, 10 N·m by
  default). For a scenario whose ``[actuator] kind`` is ``"dc_motor"`` or ``"velocity"`` the
  command itself, in its unit (``command_unit``: ``"V"`` or ``"rad/s"``), within
  ±``command_limit`` (the supply, or the speed limit): the action space is in volts or rad/s
  (docs/actuators.md). An agent that wants [−1, 1] wraps it in
  ``gymnasium.wrappers.RescaleAction(env, -1.0, 1.0)``.
- Observation: the state (x1 position [m], x2 speed [m/s], x3 pitch [rad], x4 pitch rate
  [rad/s], x5 yaw [rad], x6 yaw rate [rad/s]), float64 or float32 (``dtype=``); with
  ``observe="sensors"`` the three readings (x1, x3, x5) through the sensor model instead.
- Reset: x1, x3, x5 drawn uniformly within ±(0.1 m, 0.2 rad, 0.3 rad), the paper's x0, the
  rates zero.
- Reward, in [0, 1]: 1 − min(1, (x3/(π/2))² + 0.1·x1² + 0.1·x5² + 0.01·(x2² + x4² + x6²)
  + 0.001·|a|²), a the action as a share of its bound (the action itself for the torque kind); 0 on the step that ends the episode by a fall.
- Termination: |pitch| ≥ π/2 or a state that is no longer finite. Truncation at
  ``max_episode_steps`` (2000 = 10 s at 200 Hz).
- ``randomize={"m_b": 0.1, ...}`` scales each named Table 1 parameter by a factor drawn
  uniformly in [1 − w, 1 + w] per episode, from the episode's seed; ``"delay": D`` draws the
  delay uniformly over the whole steps of dt in [0, D] seconds (at most ten periods);
  ``"noise": w`` scales the scenario's sensor noise σ by 1 + w·U(−1, 1); ``"actuator.NAME": w``
  scales a drive key of the scenario's ``[actuator]`` (``back_emf``, ``resistance``, ``gear``,
  ``rotor_inertia``, the frictions, ``speed_gain``; not its limits), drawn after the rest so an
  env that randomises none of them draws as before.
  ``reset(options={"params": {"m_b": 50.0, "delay": 0.004, "noise": [0, 1e-3, 5e-4]}})``
  sets exact values for one episode. ``info`` of ``reset`` reports the episode's factors, delay
  [s] and noise σ. The sensor noise of an episode comes from its own stream, drawn from the
  same seed.
- Seeding: ``reset(seed=s)`` seeds the episodes' generator (ChaCha8, in Rust) with s; each
  episode draws, in this order, 19 uniforms in [−1, 1) (x0, the eleven factors, the delay,
  the noise) and 64 bits for its sensor stream, whatever is randomised. Sub-env i of the
  vector env seeded s is the single env seeded s + i, step for step.
"""

from __future__ import annotations

import math
import os
import threading
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from twip._twip import DEFAULT_ROBOT, Balance, ScenarioText, from_toml
from twip.errors import ArgumentError, ArgumentTypeError

#: The default robot: the paper's plant (Table 1, the defaults), 200 Hz, no delay, 10 N·m
#: (the library's ``twip::study::balance::DEFAULT_ROBOT``).
DEFAULT_TOML = DEFAULT_ROBOT

#: The default robot as a scenario.
DEFAULT_SCENARIO = from_toml(DEFAULT_TOML, "<twip.envs default robot>")

#: The observation space's bound on every entry (finite, so that checkers do not warn; a
#: state that is no longer finite is reported as ±this, and ends the episode).
BOUND = float(np.finfo(np.float32).max)


Scenario = str | os.PathLike[str] | ScenarioText


def _core(scenario: Scenario | None, num_envs: int, randomize: dict | None, observe: str,
          dtype: Any, max_episode_steps: int | None, autoreset: str) -> Balance:
    if observe not in ("state", "sensors"):
        raise ArgumentError(f"observe: {observe!r}; expected 'state' or 'sensors'")
    if randomize is not None and not isinstance(randomize, dict):
        raise ArgumentTypeError(f"randomize: expected a dict of spreads, got {randomize!r}")
    if scenario is not None and not isinstance(scenario, (str, os.PathLike, ScenarioText)):
        raise ArgumentTypeError(
            f"scenario: expected a path or twip.from_toml(text), got {scenario!r}")
    try:
        dtype = np.dtype(dtype)
    except TypeError as e:
        raise ArgumentTypeError(f"dtype: {dtype!r}: {e}") from None
    if dtype not in (np.float32, np.float64):
        raise ArgumentError(f"dtype: {dtype}; expected float32 or float64")
    return Balance(scenario or DEFAULT_SCENARIO, num_envs, randomize=dict(randomize or {}),
                   observe=observe, float32=dtype == np.float32,
                   max_episode_steps=max_episode_steps, autoreset=autoreset)


def _actions(actions: Any, n: int) -> np.ndarray:
    """The actions as an (n, 2) float array (float32 and float64 pass through untouched).
    Only (n, 2) is taken, and (2,) for one env: an array of another shape with 2·n entries
    (a (2, n) array, say) is refused, never reshaped into torques for the wrong robots."""
    if np.iscomplexobj(actions):
        raise ArgumentTypeError(f"actions: complex numbers; expected ({n}, 2) real floats")
    try:
        a = actions if isinstance(actions, np.ndarray) else np.asarray(actions, dtype=np.float64)
        if a.dtype != np.float32 and a.dtype != np.float64:
            a = a.astype(np.float64)
    except (TypeError, ValueError) as e:
        raise ArgumentTypeError(f"actions: expected ({n}, 2) floats in [-1, 1]: {e}") from None
    if n == 1 and a.shape == (2,):
        return a.reshape(1, 2)
    return a  # any other shape but (n, 2) is refused, with its shape, by the core


def _seed(seed: Any) -> int | None:
    """A seed as given to ``reset``: None, or a whole number from 0 to 2**64 - 1."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ArgumentTypeError(f"seed: expected a whole number, got {seed!r}")
    if not 0 <= int(seed) < 2**64:
        raise ArgumentError(f"seed: {seed} is not in 0 to 2**64 - 1")
    return int(seed)


#: The keys ``reset``'s ``options`` takes.
RESET_OPTIONS = ("params",)


def _params(options: Any) -> dict | None:
    """The ``params`` of ``reset``'s options; any other key is refused, not ignored."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise ArgumentTypeError(f"options: expected a dict, got {options!r}")
    unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
    if unknown:
        raise ArgumentError(f"options: unknown key(s) {unknown}; expected {list(RESET_OPTIONS)}")
    params = options.get("params")
    if params is not None and not isinstance(params, dict):
        raise ArgumentTypeError(f"options: params: expected a dict, got {params!r}")
    return params


def _autoreset(mode: Any) -> AutoresetMode:
    """An autoreset mode: gymnasium's ``AutoresetMode``, its value ("NextStep"), or its name as
    the env's messages write it ("next_step")."""
    names = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
    if isinstance(mode, str) and mode.lower() in names:
        return names[mode.lower()]
    try:
        m = AutoresetMode(mode)
    except ValueError:
        raise ArgumentError(f"autoreset_mode: {mode!r}; expected next_step or same_step") from None
    if m not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise ArgumentError(f"autoreset_mode: {mode!r}; expected next_step or same_step")
    return m


def _render(x: np.ndarray, width: int = 320, height: int = 240) -> np.ndarray:
    """The robot from the side (pitch, position) with a top view of its yaw, as RGB; a state
    that is no longer finite is drawn as a frame with a red band (nothing to place)."""
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    if not np.all(np.isfinite(x)):
        img[height // 2 - 8:height // 2 + 8, :] = (213, 94, 0)
        return img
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

    def __init__(self, scenario: Scenario | None = None, randomize: dict[str, float] | None = None,
                 observe: str = "state", dtype: Any = np.float64,
                 render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ArgumentError(f"render_mode: {render_mode!r}; expected None or 'rgb_array'")
        self._core = _core(scenario, 1, randomize, observe, dtype, None, "none")
        # One env stepped from two threads takes turns (the core is not reentrant).
        self._lock = threading.Lock()
        self.render_mode = render_mode
        self.torque_limit = self._core.command_limit
        self.command_limit = self._core.command_limit
        self.command_unit = self._core.command_unit
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._core.period)}
        bound = self._core.action_bound
        self.action_space = spaces.Box(-bound, bound, shape=(2,), dtype=np.float32)
        size = 6 if observe == "state" else 3
        self.observation_space = spaces.Box(-BOUND, BOUND, shape=(size,), dtype=np.dtype(dtype))
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = _seed(seed)
        params = _params(options)
        super().reset(seed=seed)
        if seed is not None or not self._seeded:
            # The episodes' generator (in Rust) is seeded by the seed itself, so that the
            # vector env's sub-env i seeded seed + i is this env seeded so.
            self._core.seed([seed if seed is not None else int(self.np_random.integers(2**63))])
            self._seeded = True
        with self._lock:
            obs, info = self._core.reset(0, params)
        self._t = 0.0
        info["t"] = 0.0
        return obs, info

    def step(self, action):
        with self._lock:
            obs, reward, terminated, _, _ = self._core.step(_actions(action, 1))
        self._t += self._core.period
        return obs[0], float(reward[0]), bool(terminated[0]), False, {"t": self._t}

    def render(self):
        if self.render_mode == "rgb_array":
            return _render(np.array(self._core.state(0)))
        return None


class BalanceVectorEnv(VectorEnv):
    """N TWIPs stepped in one call into Rust, eight at a time in SIMD lanes: the actions, the
    physics, the observations, rewards, ends and autoresets of a step are one call. Sub-env i
    is seeded with seed + i and is then the single ``BalanceEnv`` seeded so, step for step.
    ``autoreset_mode``: ``AutoresetMode.NEXT_STEP`` (default: the step after an episode ends
    returns the reset observation, with reward 0 and neither flag) or ``SAME_STEP`` (the ending
    step returns the reset observation; ``info["final_obs"]``, ``info["final_info"]`` and
    ``info["_final_obs"]`` carry the last one)."""

    def __init__(self, num_envs: int = 1, scenario: Scenario | None = None,
                 randomize: dict[str, float] | None = None, observe: str = "state",
                 dtype: Any = np.float64, max_episode_steps: int = 2000,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 render_mode: str | None = None) -> None:
        self.autoreset_mode = _autoreset(autoreset_mode)
        self.metadata = {"autoreset_mode": self.autoreset_mode, "render_modes": []}
        # The counts are checked in Rust (whole numbers, within the caps), not truncated here.
        self._core = _core(scenario, num_envs, randomize, observe, dtype, max_episode_steps,
                           "next_step" if self.autoreset_mode == AutoresetMode.NEXT_STEP else "same_step")
        self.num_envs = self._core.num_envs
        # One env stepped from two threads takes turns (the core is not reentrant).
        self._lock = threading.Lock()
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.torque_limit = self._core.command_limit
        self.command_limit = self._core.command_limit
        self.command_unit = self._core.command_unit
        size = 6 if observe == "state" else 3
        bound = self._core.action_bound
        self.single_action_space = spaces.Box(-bound, bound, shape=(2,), dtype=np.float32)
        self.single_observation_space = spaces.Box(-BOUND, BOUND, shape=(size,),
                                                   dtype=np.dtype(dtype))
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._seeded = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        params = _params(options)
        if seed is not None:
            if isinstance(seed, (list, tuple, np.ndarray)):
                seeds = list(seed)
            else:
                first = _seed(seed)
                seeds = [first + i for i in range(self.num_envs)]
            self._core.seed(seeds)
            self._seeded = True
        elif not self._seeded:
            entropy = seeding.np_random(None)[0].integers(2**63, size=self.num_envs)
            self._core.seed([int(s) for s in entropy])
            self._seeded = True
        # info: each env's factors, delay and noise, with their masks (gymnasium's layout).
        with self._lock:
            return self._core.reset_all(params)

    def step(self, actions):
        with self._lock:
            obs, reward, terminated, truncated, final = self._core.step(
                _actions(actions, self.num_envs))
        info: dict[str, Any] = {}
        if final is not None:
            final_obs, ended = final
            boxed = np.empty(self.num_envs, dtype=object)
            for i in np.flatnonzero(ended):
                boxed[i] = final_obs[i]
            info["final_obs"] = boxed
            info["_final_obs"] = ended
            info["final_info"] = {}
        return obs, reward, terminated, truncated, info
