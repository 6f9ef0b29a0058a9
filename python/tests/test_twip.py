"""The Python package against the CLI, the library and Gymnasium's rules."""

import csv
import os
import subprocess
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import twip
from twip.envs import DEFAULT_SCENARIO, DEFAULT_TOML

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"


def twip_cli(*args: str) -> str:
    """Runs the CLI (`TWIP_BIN`, or `cargo run --release` from the repository); its stdout."""
    binary = os.environ.get("TWIP_BIN")
    cmd = [binary] if binary else ["cargo", "run", "--quiet", "--release", "--"]
    return subprocess.run(cmd + list(args), cwd=ROOT, check=True, capture_output=True,
                          encoding="utf-8").stdout


def test_lane_isa_is_what_the_cli_reports():
    line = twip_cli("--version").strip()
    assert twip.LANE_ISA in ("AVX-512", "AVX2 + FMA", "baseline")
    assert line.endswith(f"(lanes: {twip.LANE_ISA})"), line


@pytest.mark.parametrize("name", ["regulation", "hardware"])
def test_run_scenario_equals_the_cli_bit_for_bit(tmp_path, name):
    twip_cli("run", str(CONFIGS / f"{name}.toml"), "--out", str(tmp_path))
    scenario_dir = next(tmp_path.iterdir())
    rows = list(csv.DictReader(open(scenario_dir / "indices.csv")))
    runs = twip.run_scenario(str(CONFIGS / f"{name}.toml"))
    assert sorted(runs) == sorted({r["controller"] for r in rows})
    compared = 0
    for r in rows:
        run = runs[r["controller"]]
        i = ["x1", "x3", "x5"].index(r["output"])
        assert run.outcome == r["outcome"]
        for key in ("itse", "itae", "ise", "iae"):
            assert getattr(run, key)[i] == float(r[key]), (name, r["controller"], key)
            compared += 1
        for key in ("peak_torque", "effort", "chattering"):
            assert getattr(run, key) == float(r[key])
        settle = run.settling_time[i]
        assert (settle is None and r["settling_time"] == "") or settle == float(r["settling_time"])
    print(f"{name}: {compared} indices equal to indices.csv bit for bit")
    # The trace: the CLI's file, column by column.
    kind = rows[0]["controller"]
    with open(scenario_dir / f"trace_{kind}.csv") as f:
        header = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",")
    trace = runs[kind].trace
    assert list(trace) == header
    for j, column in enumerate(header):
        assert np.array_equal(trace[column], data[:, j]), column


def test_design_matches_the_library_json():
    import json

    binary = os.environ.get("TWIP_BIN")
    cmd = [binary] if binary else ["cargo", "run", "--quiet", "--release", "--"]
    out = subprocess.run(cmd + ["design", str(CONFIGS / "regulation.toml"), "--json"], cwd=ROOT,
                         check=True, capture_output=True, text=True).stdout
    lib = json.loads(out)
    d = twip.design(str(CONFIGS / "regulation.toml"))
    for ours, theirs in (("A", "a"), ("B", "b"), ("K", "k"), ("L1", "l1"), ("Aq", "aq"), ("G", "g")):
        assert np.array_equal(d[ours], np.array(lib[theirs])), ours
    placed = [complex(re, im) for re, im in lib["placed_poles"]]
    assert sorted(d["poles"].tolist(), key=lambda z: (z.real, z.imag)) == sorted(placed, key=lambda z: (z.real, z.imag))
    # The loop the design promises: eig(A − B·K) are the placed poles.
    eig = np.linalg.eigvals(d["A"] - d["B"] @ d["K"])
    assert np.allclose(sorted(eig, key=lambda z: (z.real, z.imag)), sorted(placed, key=lambda z: (z.real, z.imag)), atol=1e-8)


def test_bad_input_raises_twip_error_with_the_message():
    with pytest.raises(twip.Error, match="no such scenario"):
        twip.run_scenario("missing.toml")
    with pytest.raises(ValueError, match="dt"):
        twip.run_scenario(twip.from_toml("name = 'x'\n[simulation]\ndt = -1.0\n"))
    with pytest.raises(twip.Error, match="controller"):
        twip.run_scenario(str(CONFIGS / "regulation.toml"), controllers=["nope"])


def test_the_single_env_passes_check_env_without_warnings():
    env = gym.make("twip/Balance-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def run_episode(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, r, term, trunc, _ = env.step(policy(obs))
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            return np.array(observations), np.array(rewards), term, trunc


def test_state_feedback_balances_a_whole_episode_and_random_torques_fall():
    K = twip.design()["K"]
    env = gym.make("twip/Balance-v0")
    obs, rewards, term, trunc = run_episode(env, lambda x: np.clip(-K @ x / 10.0, -1, 1), 1)
    assert trunc and not term and len(rewards) == 2000
    assert np.all((0 <= rewards) & (rewards <= 1)) and rewards.mean() > 0.95
    assert abs(obs[-1][2]) < 0.01, obs[-1]
    rng = np.random.default_rng(0)
    obs, rewards, term, trunc = run_episode(env, lambda x: rng.uniform(-1, 1, 2), 2)
    assert term and not trunc and len(rewards) < 2000
    assert abs(obs[-1][2]) >= np.pi / 2 and rewards[-1] == 0.0


def test_the_same_seed_and_actions_give_the_same_observations():
    def trace(seed):
        env = gym.make("twip/Balance-v0", observe="sensors",
                       scenario=str(CONFIGS / "hardware.toml"), randomize={"m_b": 0.2})
        rng = np.random.default_rng(7)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(50):
            out.append(env.step(rng.uniform(-0.2, 0.2, 2))[0])
        return np.array(out)
    assert np.array_equal(trace(11), trace(11))
    assert not np.array_equal(trace(11), trace(12))


def test_randomised_and_exact_parameters_are_used():
    env = gym.make("twip/Balance-v0", randomize={"m_b": 0.3})
    _, info = env.reset(seed=4)
    assert info["factors"][1] != 1.0 and abs(info["factors"][1] - 1.0) <= 0.3
    assert np.all(np.delete(info["factors"], 1) == 1.0)
    # An exact, much heavier body falls faster under the same torques.
    def fall_step(params):
        e = gym.make("twip/Balance-v0")
        e.reset(seed=9, options={"params": params})
        for k in range(2000):
            if e.step(np.array([0.0, 0.0]))[2]:
                return k
        return None
    # (Twice the body's mass, its pitch inertia kept: the upright's growth rate
    # √(m_b·g·l / (i2 + m_b·l²)) goes from 4.5 to 5.6 rad/s.)
    light, heavy = fall_step({"m_b": 45.0}), fall_step({"m_b": 90.0})
    assert light is not None and heavy is not None and heavy < light, (light, heavy)


def test_sub_env_i_is_the_single_env_seeded_with_seed_plus_i():
    n, seed = 11, 100
    venv = gym.make_vec("twip/Balance-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        randomize={"m_b": 0.1})
    assert isinstance(venv.unwrapped, gym.vector.VectorEnv)
    assert not isinstance(venv.unwrapped, gym.vector.SyncVectorEnv)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-0.3, 0.3, size=(40, n, 2))
    obs, _ = venv.reset(seed=seed)
    vec = [obs]
    for a in actions:
        vec.append(venv.step(a)[0])
    vec = np.array(vec)
    for i in (0, 7, 8, 10):
        env = gym.make("twip/Balance-v0", randomize={"m_b": 0.1})
        o, _ = env.reset(seed=seed + i)
        single = [o] + [env.step(a[i])[0] for a in actions]
        assert np.array_equal(np.array(single), vec[:, i]), i


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_autoreset_modes(mode):
    venv = gym.make_vec("twip/Balance-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, max_episode_steps=5)
    assert venv.metadata["autoreset_mode"] == mode
    venv.reset(seed=0)
    zero = np.zeros((3, 2))
    for _ in range(4):
        _, _, term, trunc, _ = venv.step(zero)
        assert not trunc.any()
    obs, reward, term, trunc, info = venv.step(zero)
    assert trunc.all() and not term.any()
    if mode == AutoresetMode.SAME_STEP:
        assert info["_final_obs"].all()
        assert all(abs(o[2]) <= 0.2 for o in obs)  # reset states
    obs, reward, term, trunc, info = venv.step(zero)
    if mode == AutoresetMode.NEXT_STEP:
        assert np.all(reward == 0.0) and not term.any() and not trunc.any()
        assert all(abs(o[2]) <= 0.2 and o[1] == 0.0 for o in obs)  # the reset states


def test_terminated_is_a_fall_truncated_is_the_time_limit():
    venv = gym.make_vec("twip/Balance-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        max_episode_steps=300)
    venv.reset(seed=1)
    K = twip.design()["K"]
    seen_term = seen_trunc = False
    obs = venv.reset(seed=1)[0]
    for _ in range(300):
        a = np.stack([np.clip(-K @ obs[0] / 10, -1, 1), np.ones(2)])
        obs, _, term, trunc, _ = venv.step(a)
        seen_term |= bool(term[1]) and not bool(term[0])
        if trunc[0]:
            seen_trunc = True
            break
    assert seen_term and seen_trunc


def test_render_draws_an_image():
    env = gym.make("twip/Balance-v0", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert (img != 255).any() and (img == 255).any()


def test_the_numpy_baseline_is_the_same_physics():
    # bench/numpy_env.py, the baseline of the speed comparison, must integrate the same model:
    # the same robots from the same states under the same torques stay within 1e-9 of twip's.
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from numpy_env import NumpyRobots

    n = 9
    rng = np.random.default_rng(5)
    x0 = rng.uniform(-1, 1, size=(n, 6)) * [0.1, 0.2, 0.2, 0.3, 0.3, 0.1]
    robots = twip.Robots(DEFAULT_SCENARIO, n)
    for i in range(n):
        robots.reset(i, x0[i])
    ref = NumpyRobots(n)
    ref.x = x0.copy()
    for _ in range(100):
        a = rng.uniform(-0.5, 0.5, size=(n, 2))
        x, _, _, _ = robots.step(a * 10.0)
        ref.step(a)
    assert np.abs(x).max() > 0.1
    assert np.abs(x - ref.x).max() < 1e-9, np.abs(x - ref.x).max()


def test_the_sb3_style_adapter_reports_terminal_observations(capsys):
    import runpy

    ns = runpy.run_path(str(Path(__file__).resolve().parents[1] / "examples" / "sb3_style.py"))
    env = ns["SB3VecEnv"](num_envs=4, max_episode_steps=400)
    env.reset()
    for k in range(400):
        obs, rewards, dones, infos = env.step(np.ones((4, 2)))  # full torque: they fall
        if dones.any():
            i = int(np.flatnonzero(dones)[0])
            assert "terminal_observation" in infos[i]
            assert abs(infos[i]["terminal_observation"][2]) >= np.pi / 2
            assert not infos[i]["TimeLimit.truncated"]
            assert abs(obs[i][2]) <= 0.2  # already reset
            break
    else:
        raise AssertionError("full torque did not make a robot fall in 2 s")
    ns["main"]()
    assert "16 episodes of 400 steps" in capsys.readouterr().out


# The default robot with noisy sensors.
NOISY = twip.from_toml(DEFAULT_TOML + """
[sensor]
noise = [0.0, 0.001, 0.0005]
seed = 3
""")


@pytest.mark.parametrize("scenario", [NOISY, str(CONFIGS / "hardware.toml")])
def test_randomised_delay_and_noise_per_sub_env_equal_the_single_env(scenario):
    # Lanes of one batch with different delays (the spans path) and, for hardware.toml, the
    # motor envelope (step by step): every sub-env is still the single env seeded seed + i.
    n, seed = 9, 40
    kw = dict(scenario=scenario, observe="sensors", randomize={"delay": 0.004, "noise": 0.5, "l": 0.1})
    venv = gym.make_vec("twip/Balance-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.3, 0.3, size=(30, n, 2))
    obs, _ = venv.reset(seed=seed)
    vec = np.array([obs] + [venv.step(a)[0] for a in actions])
    delays = set()
    for i in range(n):
        env = gym.make("twip/Balance-v0", **kw)
        o, info = env.reset(seed=seed + i)
        delays.add(info["delay"])
        assert 0.5 <= info["noise"][1] / 0.001 <= 1.5
        single = np.array([o] + [env.step(a[i])[0] for a in actions])
        assert np.array_equal(single, vec[:, i]), i
    assert len(delays) >= 3, delays


def test_the_delay_is_applied():
    def trace(delay):
        env = gym.make("twip/Balance-v0")
        env.reset(seed=2, options={"params": {"delay": delay}})
        return np.array([env.step(np.array([0.5, 0.5]))[0] for _ in range(20)])
    none, late = trace(0.0), trace(0.005)
    assert not np.array_equal(none, late)
    # With one period of delay the first action reaches the wheels a period later: the first
    # step is the unforced fall.
    unforced = gym.make("twip/Balance-v0")
    unforced.reset(seed=2)
    assert np.array_equal(late[0], unforced.step(np.zeros(2))[0])
    # Delays of several periods are taken (up to ten periods), each one a period later.
    two = trace(0.01)
    assert not np.array_equal(two, late)
    np.testing.assert_array_equal(two[:2], np.array([unforced_step(k) for k in (1, 2)]))
    with pytest.raises(twip.Error, match="delay"):
        gym.make("twip/Balance-v0").reset(seed=0, options={"params": {"delay": 0.06}})


def unforced_step(k):
    """The observation after k unforced steps from the reset of seed 2."""
    env = gym.make("twip/Balance-v0")
    env.reset(seed=2)
    for _ in range(k):
        obs = env.step(np.zeros(2))[0]
    return obs


def test_sweep_equals_the_cli_sweep_csv_bit_for_bit(tmp_path):
    args = ["--set", "variation.scale=1.0:1.6:3", "--monte-carlo", "4", "--seed", "7",
            "--controllers", "ismc,state_feedback"]
    twip_cli("sweep", str(CONFIGS / "regulation.toml"), *args, "--out", str(tmp_path))
    (csv_path,) = tmp_path.glob("*/sweep.csv")
    rows = list(csv.DictReader(open(csv_path)))
    cols = twip.sweep(str(CONFIGS / "regulation.toml"), set=["variation.scale=1.0:1.6:3"],
                      monte_carlo=4, seed=7, controllers=["ismc", "state_feedback"])
    assert list(cols) == list(rows[0]) and len(cols["point"]) == len(rows) == 24
    for name, column in cols.items():
        for value, r in zip(column, rows):
            cell = r[name]
            if name in ("controller", "outcome"):
                assert value == cell
            elif name == "holds":
                assert bool(value) == (cell == "true")
            elif name in ("point", "sample"):
                assert value == int(cell)
            elif cell == "":
                assert np.isnan(value), name
            else:
                assert value == float(cell), name  # shortest round-trip text: the same bits
    assert cols["point"].dtype == np.int64 and cols["itse_x3"].dtype == np.float64
    print(f"sweep: {len(rows)} rows x {len(cols)} columns equal to sweep.csv")
    with pytest.raises(twip.Error, match="^invalid perturb: perturbs Monte-Carlo samples"):
        twip.sweep(str(CONFIGS / "regulation.toml"), perturb=["m_b"])


def test_the_randomised_factors_are_the_ones_simulated():
    # The env's trajectory is the low-level Robots' with the factors its reset reported.
    env = gym.make("twip/Balance-v0", randomize={"m_b": 0.3, "l": 0.2})
    obs, info = env.reset(seed=4)
    assert abs(info["factors"][1] - 1.0) > 1e-3 and abs(info["factors"][3] - 1.0) > 1e-3
    robots = twip.Robots(DEFAULT_SCENARIO, 1)
    robots.reset(0, np.asarray(obs, dtype=np.float64), factors=info["factors"])
    nominal = twip.Robots(DEFAULT_SCENARIO, 1)
    nominal.reset(0, np.asarray(obs, dtype=np.float64))
    rng = np.random.default_rng(2)
    for _ in range(30):
        a = rng.uniform(-0.3, 0.3, 2)
        o = env.step(a)[0]
        x = robots.step(a.reshape(1, 2) * 10.0, read=False)[0][0]
        xn = nominal.step(a.reshape(1, 2) * 10.0, read=False)[0][0]
        assert np.array_equal(o, x)
    assert not np.array_equal(x, xn)


def test_the_reward_is_the_documented_formula():
    env = gym.make("twip/Balance-v0")
    env.reset(seed=3)
    w = np.array([0.1, 0.01, 1.0 / (np.pi / 2) ** 2, 0.01, 0.1, 0.01])
    for a in ([0.3, -0.2], [1.0, 1.0], [0.0, 0.0]):
        a = np.array(a, dtype=np.float32)  # the action space's dtype, taken as is
        obs, r, term, _, _ = env.step(a)
        cost = float(obs**2 @ w) + 0.001 * float(np.sum(np.square(a.astype(np.float64))))
        expected = 0.0 if term else 1.0 - min(1.0, cost)
        assert abs(r - expected) < 1e-12, (r, expected)


def test_actions_of_any_float_dtype_and_bad_actions():
    venv = gym.make_vec("twip/Balance-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        dtype=np.float32)
    venv.reset(seed=0)
    a = np.full((3, 2), 0.25)
    o64 = venv.step(a)[0]
    venv.reset(seed=0)
    o32 = venv.step(a.astype(np.float32))[0]
    venv.reset(seed=0)
    olist = venv.step(a.tolist())[0]
    assert o64.dtype == np.float32 and np.array_equal(o64, o32) and np.array_equal(o64, olist)
    with pytest.raises(twip.Error, match=r"actions\[1\]"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]))
    with pytest.raises(twip.Error, match="shape"):
        venv.step(np.zeros((2, 2)))
    with pytest.raises(twip.Error, match="unknown parameter"):
        gym.make("twip/Balance-v0", randomize={"mass": 0.1})
    with pytest.raises(twip.Error, match="params: m_b"):
        gym.make("twip/Balance-v0").reset(seed=0, options={"params": {"m_b": -1.0}})


def test_the_notebook_example_prints_what_readme_shows():
    # The package's README shows the example's output; the example runs from the root.
    import sys

    out = subprocess.run([sys.executable, str(ROOT / "python" / "examples" / "notebook.py")],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    readme = (ROOT / "python" / "README.md").read_text()
    start = readme.index("<!-- python/examples/notebook.py: start -->\n```text\n")
    start += len("<!-- python/examples/notebook.py: start -->\n```text\n")
    shown = readme[start:readme.index("```\n<!-- python/examples/notebook.py: end -->")]
    lines = out.splitlines()
    # Its last line says whether matplotlib drew the figure: it depends on the machine.
    assert lines[-1] in ("wrote pitch.png", "(matplotlib is not installed: no figure)")
    assert "\n".join(lines[:-1]) + "\n" == shown
    runs = twip.run_scenario(str(CONFIGS / "hardware.toml"), controllers=["lqr"], trace=False)
    assert f"pitch ITSE {runs['lqr'].itse[1]:.4f}" in shown


def test_a_scenario_is_a_path_or_from_toml_never_a_guess(tmp_path):
    # A pathlib.Path is a path; a missing file is a FileNotFoundError that is a twip.Error.
    runs = twip.run_scenario(CONFIGS / "regulation.toml", controllers="ismc", trace=False)
    assert runs["ismc"].completed
    missing = tmp_path / "nope.toml"
    for source in (missing, str(missing)):
        with pytest.raises(FileNotFoundError) as e:
            twip.run_scenario(source)
        assert isinstance(e.value, twip.Error) and isinstance(e.value, twip.MissingFileError)
        assert "nope.toml" in str(e.value)
    # A string with an `=` is a path too, not TOML text read by accident.
    with pytest.raises(twip.MissingFileError):
        twip.design("name = 'x'")
    # TOML text goes through from_toml, which checks it at once.
    text = (CONFIGS / "regulation.toml").read_text()
    s = twip.from_toml(text, "mine.toml")
    assert s.name == "regulation" and s.toml == text
    assert np.array_equal(twip.design(s)["K"], twip.design(CONFIGS / "regulation.toml")["K"])
    with pytest.raises(twip.ScenarioError, match="mine.toml") as e:
        twip.from_toml(text.replace("dt = 0.001", "dt = -1.0"), "mine.toml")
    assert isinstance(e.value, ValueError)
    with pytest.raises(twip.ArgumentTypeError):
        twip.run_scenario(3)
