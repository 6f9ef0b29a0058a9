"""Stable-Baselines3-style use of twip's vector environment, without requiring SB3.

SB3's `VecEnv` protocol is `reset() -> obs`, `step_async(actions)` then `step_wait() ->
(obs, rewards, dones, infos)`, with the episode that ended kept in
`infos[i]["terminal_observation"]` and `infos[i]["TimeLimit.truncated"]`. `SB3VecEnv` gives
that protocol over `gymnasium.make_vec("twip/Balance-v0", ...)` in same-step autoreset mode;
with SB3 installed, subclass `stable_baselines3.common.vec_env.VecEnv` the same way.

    python python/examples/sb3_style.py      # runs a state-feedback "policy" through it
"""

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

import twip


class SB3VecEnv:
    """The SB3 `VecEnv` protocol over twip's Rust-batched vector env."""

    def __init__(self, num_envs: int, seed: int = 0, **kwargs):
        self.env = gym.make_vec("twip/Balance-v0", num_envs=num_envs,
                                vectorization_mode="vector_entry_point",
                                autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        self.num_envs = num_envs
        self.observation_space = self.env.single_observation_space
        self.action_space = self.env.single_action_space
        self._seed = seed
        self._actions = None

    def reset(self) -> np.ndarray:
        obs, _ = self.env.reset(seed=self._seed)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.env.step(self._actions)
        dones = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, infos

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()


def main() -> None:
    env = SB3VecEnv(num_envs=8, max_episode_steps=400)
    K = twip.design()["K"]
    obs = env.reset()
    returns, episodes, totals = np.zeros(8), 0, []
    for _ in range(1000):
        actions = np.clip(-(obs @ K.T) / 10.0, -1.0, 1.0)
        obs, rewards, dones, infos = env.step(actions)
        returns += rewards
        for i in np.flatnonzero(dones):
            assert infos[i]["TimeLimit.truncated"], "state feedback keeps every robot upright"
            totals.append(returns[i])
            returns[i] = 0.0
            episodes += 1
    print(f"{episodes} episodes of 400 steps, mean return {np.mean(totals):.1f} (at most 400)")


if __name__ == "__main__":
    main()
