"""twip from Python: the two-wheeled inverted pendulum of the paper "Observer-Based Integral
Sliding Mode Controller for a Two-Wheeled Inverted Pendulum", simulated in Rust.

A scenario is a path (``str`` or ``os.PathLike``) or ``from_toml(text)``, the scenario of
TOML text; a path that names no file raises ``MissingFileError`` (a ``FileNotFoundError``).

- ``run_scenario(scenario, controllers=None)`` runs a scenario as ``twip run`` does and
  returns ``{controller: Run}`` with the indices and the trace as numpy arrays;
- ``design(scenario=None)`` gives the design's matrices for python-control;
- ``sweep(scenario, set=[...], monte_carlo=N, ...)`` runs a sweep as ``twip sweep`` does
  and returns the rows of ``sweep.csv`` as numpy columns;
- ``identify(log, scenario, free=[...])`` fits the robot's own parameters to its log as
  ``twip identify --json`` does (the log a path or a mapping of numpy columns);
- ``tune(scenario, controller="ismc_antiwindup", **options)`` tunes a design as
  ``twip tune`` does and returns the scenario it would write, the design, the held-out table
  and the trade-off front as numpy arrays;
- ``view(folder)`` writes the animated page of a run folder as ``twip view`` does, and
  ``Run.view()`` shows one run's page inline in Jupyter (a ``Page``);
- ``Robots`` steps N robots with their hardware in Rust with the torques you give them;
  ``Balance`` is the Gymnasium environment's core (``twip/Balance-v0``, registered when
  gymnasium is installed: ``twip.envs``), a whole env step of N robots in one call.

Errors raise the classes of ``twip.errors``, each a ``twip.Error`` carrying the library's
message and also the built-in exception of its kind (``ScenarioError`` is a ``ValueError``,
``MissingFileError`` a ``FileNotFoundError``, ``ArgumentTypeError`` a ``TypeError``, ...);
they pickle, so they cross process boundaries with their message.

``LANE_ISA`` names the instruction set the lane engines run on this CPU ("AVX-512",
"AVX2 + FMA" or "baseline"): quote it beside any speed figure.
"""

from twip._twip import (LANE_ISA, Balance, Robots, Run, ScenarioText, design, from_toml,
                        identify, run_scenario, sweep, tune, view)
from twip.page import Page
from twip.errors import (ArgumentError, ArgumentTypeError, Error, FileError, LogError,
                         MissingFileError, NumericalError, OutputError, ScenarioError)

__all__ = ["ArgumentError", "ArgumentTypeError", "Balance", "Error", "FileError", "LANE_ISA",
           "LogError", "MissingFileError", "NumericalError", "OutputError", "Page", "Robots", "Run",
           "ScenarioError", "ScenarioText", "design", "from_toml", "identify", "run_scenario",
           "sweep", "tune", "view"]

try:  # The Gymnasium environment, when gymnasium is installed.
    import gymnasium as _gym
except ImportError:  # pragma: no cover - gymnasium is optional
    _gym = None

if _gym is not None and "twip/Balance-v0" not in _gym.registry:
    _gym.register(
        id="twip/Balance-v0",
        entry_point="twip.envs:BalanceEnv",
        vector_entry_point="twip.envs:BalanceVectorEnv",
        max_episode_steps=2000,
    )
