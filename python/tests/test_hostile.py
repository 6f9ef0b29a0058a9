"""Regression tests of issue 31's hostile cases at the Python boundary: each case failed before
(an abort, a PanicException, a bare OverflowError or TypeError, a wrong reshape, a silent
ignore, an exception that does not pickle) and must now raise a ``twip.Error`` subclass that
names the argument, or behave as documented. Then a property test (hypothesis) over actions,
seeds, options and params of arbitrary shape and type."""

import concurrent.futures
import math
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twip
from twip.envs import DEFAULT_SCENARIO, BalanceEnv, BalanceVectorEnv, _render

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"


# --- Exceptions that a caller can catch, and that cross processes ---------------------------


def test_regression_every_error_class_pickles_with_its_message():
    classes = [twip.Error, twip.ScenarioError, twip.ArgumentError, twip.ArgumentTypeError,
               twip.NumericalError, twip.FileError, twip.MissingFileError, twip.OutputError]
    for cls in classes:
        assert issubclass(cls, twip.Error)
        e = cls("m_b: -1 must be > 0")
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is cls and str(back) == str(e)
    assert twip.Error.__module__ == "twip.errors"


def test_regression_a_raised_error_pickles_and_keeps_its_kind():
    with pytest.raises(twip.Error) as info:
        twip.Balance(DEFAULT_SCENARIO, 0)
    back = pickle.loads(pickle.dumps(info.value))
    assert isinstance(back, twip.ArgumentError) and "num_envs" in str(back)


def _bad_scenario(_):
    return twip.run_scenario(twip.from_toml("name = 'x'\n[simulation]\ndt = -1.0\n"))


def test_regression_an_error_crosses_a_process_pool_with_its_message():
    with concurrent.futures.ProcessPoolExecutor(max_workers=1) as pool:
        with pytest.raises(twip.ScenarioError, match="dt"):
            pool.submit(_bad_scenario, 0).result(timeout=120)


def test_regression_error_classes_are_the_builtin_kinds():
    with pytest.raises(FileNotFoundError):
        twip.run_scenario(Path("/nonexistent/robot.toml"))
    with pytest.raises(twip.MissingFileError):
        twip.run_scenario("/nonexistent/robot.toml")
    with pytest.raises(ValueError):
        twip.run_scenario(twip.from_toml("name = 'x'\n[simulation]\ndt = -1.0\n"))
    with pytest.raises(TypeError):
        twip.Balance(DEFAULT_SCENARIO, 1.5)


def test_regression_a_path_object_is_a_path():
    runs = twip.run_scenario(CONFIGS / "regulation.toml", trace=False)
    assert runs["ismc"].completed


# --- Sizes checked before anything is allocated ---------------------------------------------


@pytest.mark.parametrize("n", [2**40, 2**60, 10**8])
def test_regression_huge_robot_counts_are_refused_not_aborted(n):
    with pytest.raises(twip.ArgumentError, match="num_envs"):
        twip.Balance(DEFAULT_SCENARIO, n)
    with pytest.raises(twip.ArgumentError, match="num_envs"):
        twip.Robots(DEFAULT_SCENARIO, n)


def test_regression_make_vec_with_a_huge_count_is_refused():
    with pytest.raises(twip.ArgumentError, match="num_envs"):
        gym.make_vec("twip/Balance-v0", num_envs=10**8, vectorization_mode="vector_entry_point")


def test_regression_a_sweep_too_large_for_memory_is_refused_before_it_runs():
    with pytest.raises(twip.ArgumentError, match="monte_carlo"):
        twip.sweep(CONFIGS / "regulation.toml", monte_carlo=10**7)
    with pytest.raises(twip.ArgumentError, match="monte_carlo"):
        twip.sweep(CONFIGS / "regulation.toml", monte_carlo=10**9)


def test_regression_a_trace_too_large_for_memory_is_refused_before_the_run():
    # 2·10^10 steps is refused by the step cap; a cap raised to hold them leaves the trace
    # to the memory check, which refuses it before the run starts.
    text = ("name = 'long'\ncontrollers = ['state_feedback']\n[simulation]\ndt = 0.001\n"
            "t_end = 20000000.0\nmax_steps = 30000000000\n")
    with pytest.raises(twip.ArgumentError, match="trace"):
        twip.run_scenario(twip.from_toml(text))


# --- Arguments named in the error -----------------------------------------------------------


@pytest.mark.parametrize("kwargs, match", [
    ({"every": -1}, "every"),
    ({"every": 0}, "every"),
    ({"every": 2.5}, "every"),
])
def test_regression_bad_every_names_the_argument(kwargs, match):
    with pytest.raises(twip.ArgumentError, match=match):
        twip.run_scenario(CONFIGS / "regulation.toml", **kwargs)


def test_regression_negative_seeds_and_counts_name_the_argument():
    with pytest.raises(twip.ArgumentError, match="seed"):
        twip.sweep(CONFIGS / "regulation.toml", monte_carlo=2, seed=-1)
    with pytest.raises(twip.ArgumentError, match="monte_carlo"):
        twip.sweep(CONFIGS / "regulation.toml", monte_carlo=-3)
    with pytest.raises(twip.ArgumentError, match="num_envs"):
        twip.Balance(DEFAULT_SCENARIO, -2)
    env = BalanceEnv()
    with pytest.raises(twip.ArgumentError, match="seed"):
        env.reset(seed=-5)
    venv = BalanceVectorEnv(num_envs=2)
    with pytest.raises(twip.ArgumentError, match="seed"):
        venv.reset(seed=[1, -1])
    robots = twip.Robots(DEFAULT_SCENARIO, 1)
    with pytest.raises(twip.ArgumentError, match="stream"):
        robots.reset(0, np.zeros(6), stream=-1)
    with pytest.raises(twip.ArgumentError, match=r"^i: -1 is negative; expected 0 to 0"):
        robots.reset(-1, np.zeros(6))


def test_regression_a_fractional_num_envs_is_refused_not_truncated():
    with pytest.raises(twip.ArgumentTypeError, match="num_envs"):
        BalanceVectorEnv(num_envs=1.5)


def test_regression_a_parameter_that_is_not_a_number_names_the_key():
    env = BalanceEnv()
    with pytest.raises(twip.ArgumentTypeError, match="params: m_b"):
        env.reset(seed=1, options={"params": {"m_b": "x"}})
    with pytest.raises(twip.ArgumentTypeError, match="randomize: m_b"):
        BalanceEnv(randomize={"m_b": "x"})


def test_regression_unknown_reset_options_are_refused():
    env = BalanceEnv()
    with pytest.raises(twip.ArgumentError, match="options: unknown"):
        env.reset(seed=1, options={"parms": {"m_b": 40.0}})
    venv = BalanceVectorEnv(num_envs=2)
    with pytest.raises(twip.ArgumentError, match="options: unknown"):
        venv.reset(seed=1, options={"randomise": True})


def test_regression_autoreset_modes_by_gymnasium_names():
    for name in ["next_step", "same_step", "NextStep", "SameStep"]:
        venv = BalanceVectorEnv(num_envs=2, autoreset_mode=name)
        assert venv.autoreset_mode.value.lower().replace("step", "") in name.lower().replace("_", "").replace("step", "")
    with pytest.raises(twip.ArgumentError, match="autoreset_mode"):
        BalanceVectorEnv(num_envs=2, autoreset_mode="disabled")


# --- The env does what it says --------------------------------------------------------------


def test_regression_a_transposed_action_is_refused_not_reshaped():
    venv = BalanceVectorEnv(num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(twip.ArgumentError, match="shape"):
        venv.step(np.zeros((2, 3)))
    with pytest.raises(twip.ArgumentError, match="shape"):
        venv.step(np.zeros(6))
    venv.step(np.zeros((3, 2)))
    env = BalanceEnv()
    env.reset(seed=0)
    env.step(np.zeros(2))  # (2,) for one env
    one = BalanceVectorEnv(num_envs=1)
    one.reset(seed=0)
    one.step(np.zeros(2))
    one.step(np.zeros((1, 2)))


def test_regression_vector_reset_info_carries_each_envs_episode():
    venv = BalanceVectorEnv(num_envs=3, randomize={"m_b": 0.2, "delay": 0.004, "noise": 0.5})
    _, info = venv.reset(seed=7)
    assert info["factors"].shape == (3, 11) and info["_factors"].all()
    assert info["delay"].shape == (3,) and info["noise"].shape == (3, 2 + 1)
    # Each row is the single env's info with the same seed.
    for i in range(3):
        env = BalanceEnv(randomize={"m_b": 0.2, "delay": 0.004, "noise": 0.5})
        _, single = env.reset(seed=7 + i)
        np.testing.assert_array_equal(info["factors"][i], single["factors"])
        assert info["delay"][i] == single["delay"]
        np.testing.assert_array_equal(info["noise"][i], single["noise"])
    assert len(set(info["factors"][:, 1])) == 3  # m_b drawn per env


def test_regression_a_step_before_the_first_reset_is_refused():
    with pytest.raises(twip.ArgumentError, match="reset"):
        BalanceEnv().step(np.zeros(2))
    with pytest.raises(twip.ArgumentError, match="reset"):
        BalanceVectorEnv(num_envs=2).step(np.zeros((2, 2)))


def test_regression_render_after_a_non_finite_state_draws_cleanly():
    img = _render(np.array([0.0, 0.0, math.nan, 0.0, math.inf, 0.0]))
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert (img != 255).any()  # the band that says there is nothing to place


def test_regression_robots_refuse_nan_torques():
    robots = twip.Robots(DEFAULT_SCENARIO, 2)
    robots.reset(0, np.zeros(6))
    robots.reset(1, np.zeros(6))
    with pytest.raises(twip.ArgumentError, match=r"torques\[1\]"):
        robots.step(np.array([[0.0, 0.0], [math.nan, 1.0]]))


# --- A property test at the boundary --------------------------------------------------------

ALLOWED = (twip.Error,)
COUNT = {"reached": 0, "refused": 0}

junk = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-2**70, max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5),
    st.lists(st.floats(allow_nan=True), max_size=5),
    st.dictionaries(st.text(max_size=4), st.floats(), max_size=3),
)
actions = st.one_of(
    junk,
    st.integers(min_value=0, max_value=3).flatmap(
        lambda r: st.lists(st.integers(min_value=0, max_value=4), min_size=r, max_size=r)
    ).map(lambda shape: np.full(shape, 0.5)),
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=4, max_size=4)
    .map(lambda v: np.array(v, dtype=np.float32).reshape(2, 2)),
)
params = st.one_of(junk, st.dictionaries(
    st.sampled_from(["m_b", "l", "delay", "noise", "g", "zz", ""]),
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=3),
              st.lists(st.floats(), max_size=4)),
    max_size=3))


seeds = st.one_of(st.none(), st.integers(min_value=0, max_value=2**64 - 1), st.integers(0, 99), junk)
good_params = st.dictionaries(st.sampled_from(["m_b", "l", "i2"]),
                              st.floats(min_value=0.01, max_value=100.0), max_size=2)
good_actions = st.lists(st.floats(min_value=-2.0, max_value=2.0), min_size=4, max_size=4).map(
    lambda v: np.array(v).reshape(2, 2))
options_st = st.one_of(st.none(), st.fixed_dictionaries({"params": good_params}), st.none(), junk,
                       st.fixed_dictionaries({"params": params}))


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=seeds, options=options_st, action=st.one_of(good_actions, good_actions, actions))
def _explore(seed, options, action):
    venv = BalanceVectorEnv(num_envs=2)
    try:
        venv.reset(seed=seed, options=options)
        venv.step(action)
        COUNT["reached"] += 1
    except ALLOWED:
        COUNT["refused"] += 1


def test_the_vector_env_raises_only_twip_errors():
    # Any other exception (a PanicException, a bare TypeError) fails the example; both
    # outcomes must be exercised, so that neither "always refused" nor "never checked" passes.
    COUNT.update(reached=0, refused=0)
    _explore()
    print(COUNT)
    assert COUNT["reached"] >= 30, COUNT
    assert COUNT["refused"] >= 50, COUNT


def test_regression_wrong_types_for_names_and_modes_are_twip_errors():
    runs = twip.run_scenario(CONFIGS / "regulation.toml", controllers="ismc", trace=False)
    assert list(runs) == ["ismc"]
    with pytest.raises(twip.ArgumentTypeError, match="controllers"):
        twip.run_scenario(CONFIGS / "regulation.toml", controllers=3)
    with pytest.raises(twip.ArgumentError, match="controllers"):
        twip.run_scenario(CONFIGS / "regulation.toml", controllers=["nope"])
    with pytest.raises(twip.ArgumentError, match="observe"):
        BalanceEnv(observe=5)
    with pytest.raises(twip.ArgumentTypeError, match="randomize"):
        BalanceEnv(randomize=[0.1])
    with pytest.raises(twip.ArgumentTypeError, match="scenario"):
        BalanceEnv(scenario=42)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_regression_gymnasiums_async_vector_env_gets_the_error_back_not_a_hang():
    envs = gym.make_vec("twip/Balance-v0", num_envs=2, vectorization_mode="async")
    try:
        with pytest.raises(twip.ArgumentError, match="options: unknown"):
            envs.reset(seed=1, options={"bogus": 1})
    finally:
        envs.close(terminate=True)


# --- Issue 51: from_toml, logs without information, endless files ---------------------------


def test_regression_from_toml_without_a_name_builds_and_reports_the_texts_own_error():
    text = (CONFIGS / "regulation.toml").read_text()
    unnamed = "\n".join(l for l in text.splitlines() if not l.lstrip().startswith("name"))
    assert twip.from_toml(unnamed).name == "text"
    with pytest.raises(twip.ScenarioError, match="simulation.dt") as caught:
        twip.from_toml(unnamed.replace("dt = 0.001", "dt = -1.0", 1))
    assert "names a folder" not in str(caught.value)


def test_regression_identify_refuses_a_log_of_zeros_and_a_special_file():
    n = 3000
    zeros = {name: np.zeros(n) for name in ("y1", "y2", "y3", "cmd_l", "cmd_r")}
    zeros["t"] = np.arange(n) * 0.004
    with pytest.raises(twip.LogError, match="no excitation"):
        twip.identify(zeros, CONFIGS / "hardware.toml", free=["l"])
    with pytest.raises(twip.FileError, match="not a file"):
        twip.identify("/dev/zero", CONFIGS / "hardware.toml", free=["l"])


def test_regression_ctrl_c_stops_a_long_sweep_within_a_second_and_leaves_no_panic():
    import os
    import signal
    import threading
    import time

    # Hundreds of thousands of runs: minutes of work, were it not stopped.
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            twip.sweep(CONFIGS / "hardware.toml", monte_carlo=400_000)
    finally:
        timer.cancel()
    took = time.monotonic() - start
    assert took < 2.0, f"KeyboardInterrupt after {took:.2f} s"
    # The request is withdrawn: the next study runs to its end.
    rows = twip.sweep(CONFIGS / "regulation.toml", set=["plant.m_b=40,45"])
    assert len(rows["point"]) == 4


def test_regression_two_threads_stepping_one_vector_env_take_turns():
    import threading

    envs = BalanceVectorEnv(num_envs=64)
    envs.reset(seed=3)
    errors: list[BaseException] = []

    def run() -> None:
        try:
            for _ in range(200):
                envs.step(np.zeros((64, 2)))
        except BaseException as e:  # noqa: BLE001 - the test reports whatever escaped
            errors.append(e)

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_regression_arrays_from_lists_work_and_bad_ones_name_the_argument():
    robots = twip.Robots(CONFIGS / "hardware.toml", 2)
    y = robots.reset(0, [0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    assert y.shape == (3,)
    robots.reset(1, (0.0,) * 6, factors=[1.0] * 11)
    x, *_ = robots.step([[0.1, 0.1], [0.0, 0.0]])
    assert x.shape == (2, 6)
    with pytest.raises(twip.ArgumentError, match=r"torques: shape \(3, 2\)"):
        robots.step(np.zeros((3, 2)))
    with pytest.raises(twip.ArgumentTypeError, match="x0"):
        robots.reset(0, ["a"] * 6)
    with pytest.raises(twip.ArgumentTypeError, match="torques: complex"):
        robots.step(np.zeros((2, 2), dtype=complex))
    env = BalanceEnv()
    env.reset(seed=1)
    with pytest.raises(twip.ArgumentTypeError, match="actions: complex"):
        env.step(np.array([0.1 + 1j, 0.0]))
