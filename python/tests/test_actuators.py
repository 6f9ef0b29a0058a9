"""The env on a DC-motor robot (docs/actuators.md): Gymnasium's checker, actions in volts."""

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import twip
from twip.envs import BalanceEnv, BalanceVectorEnv

ROOT = Path(__file__).resolve().parents[2]


def nxtway():
    text = (ROOT / "configs" / "nxtway_gs.toml").read_text()
    return twip.from_toml(text, "nxtway_gs.toml")


def test_the_dc_motor_env_passes_check_env_and_its_actions_are_volts():
    env = gym.make("twip/Balance-v0", scenario=str(ROOT / "configs" / "nxtway_gs.toml")).unwrapped
    assert env.command_unit == "V"
    assert env.command_limit == 8.0
    assert np.all(env.action_space.high == 8.0) and np.all(env.action_space.low == -8.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    # Its one remark is that volts are not [-1, 1] (an agent that wants them so wraps the env
    # in gymnasium.wrappers.RescaleAction).
    others = [str(w.message) for w in caught if "symmetric and normalized" not in str(w.message)]
    assert others == []
    scaled = gym.wrappers.RescaleAction(
        gym.make("twip/Balance-v0", scenario=str(ROOT / "configs" / "nxtway_gs.toml")),
        np.float32(-1.0), np.float32(1.0))
    assert np.all(scaled.action_space.high == 1.0)
    scaled.reset(seed=2)
    # 0.5 of the rescaled range is 4 V.
    assert np.all(np.isfinite(scaled.step(np.array([0.5, 0.5], dtype=np.float32))[0]))


def test_a_volt_is_a_volt_and_beyond_the_supply_is_clipped():
    # The same episode with 3 V and with 3 V asked as 30 V clipped to 8 V differ; 8 V and
    # 30 V are the same (the supply clips).
    def run(action):
        env = BalanceEnv(scenario=nxtway())
        env.reset(seed=4)
        return [env.step(np.array([action, action], dtype=np.float32))[0] for _ in range(20)]
    full, over, three = run(8.0), run(30.0), run(3.0)
    assert np.array_equal(np.array(full), np.array(over))
    assert not np.array_equal(np.array(full), np.array(three))
    # Forward volts drive the robot forward.
    assert full[-1][1] > 0.0


def test_the_torque_env_keeps_its_unit_action():
    env = gym.make("twip/Balance-v0")
    assert env.unwrapped.command_unit == "N·m"
    assert np.all(env.action_space.high == 1.0)


def test_the_vector_env_takes_volts_too():
    venv = BalanceVectorEnv(num_envs=3, scenario=nxtway())
    assert np.all(venv.single_action_space.high == 8.0)
    venv.reset(seed=1)
    obs = venv.step(np.full((3, 2), 2.0))[0]
    assert obs.shape == (3, 6) and np.all(np.isfinite(obs))


def test_params_and_randomize_take_the_drive_keys():
    def episode(**kwargs):
        options = kwargs.pop("options", None)
        env = BalanceEnv(scenario=nxtway(), **kwargs)
        env.reset(seed=3, options=options)
        return np.array([env.step(np.array([2.0, 2.0], dtype=np.float32))[0] for _ in range(30)])
    base = episode()
    # The same episode with the motor's back-EMF constant set, and scaled at random.
    weaker = episode(options={"params": {"actuator.back_emf": 0.3}})
    shaken = episode(randomize={"actuator.back_emf": 0.3, "actuator.resistance": 0.2})
    assert not np.array_equal(base, weaker) and not np.array_equal(base, shaken)
    # A lower k_e: the same volts drive the wheels faster (less back-EMF).
    assert weaker[-1][1] > base[-1][1]
    # An env that randomises nothing of the drive draws as it did: the same episode.
    assert np.array_equal(base, episode(randomize={"m_b": 0.0}))
    with pytest.raises(ValueError, match="actuator.supply"):
        BalanceEnv(scenario=nxtway(), randomize={"actuator.supply": 0.1})
    with pytest.raises(ValueError, match="no actuator.floor_friction to scale"):
        BalanceEnv(scenario=nxtway(), randomize={"actuator.floor_friction": 0.1})
