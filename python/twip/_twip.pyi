"""Type stubs of the Rust extension `twip._twip`, with its documentation (what an editor shows;
``help()`` at run time gives each item's first line)."""

__all__ = [
    "DEFAULT_ROBOT", "LANE_ISA", "Balance", "Robots", "Run", "ScenarioText", "design", "from_toml",
    "identify", "run_scenario", "sweep", "tune", "view",
]

import os
import pathlib

import twip.page
from typing import Any, Literal, Mapping, Optional, Sequence, TypedDict, Union, final

import numpy as np
import numpy.typing as npt

@final
class ScenarioText:
    """A scenario parsed from TOML text by :func:`from_toml`."""

    @property
    def name(self) -> str: ...
    @property
    def toml(self) -> str: ...

DEFAULT_ROBOT: str
"""The balancing task's default robot as scenario text: the paper's plant (Table 1), 200 Hz, no
delay, motors limited to ±10 N·m."""

LANE_ISA: str
"""The instruction set this CPU runs the lane engines (the env's robots, sweeps) with:
"AVX-512", "AVX2 + FMA" or "baseline", as ``twip --version`` prints it."""

def from_toml(text: str, name: str = "<text>") -> ScenarioText:
    """The scenario of TOML `text` (as a scenario file holds it), checked as a file would be;
    `name` is what error messages call it. Pass the result wherever a scenario's path goes."""

#: A scenario: a path (str or os.PathLike), or from_toml(text).
_Source = Union[str, os.PathLike[str], ScenarioText]

#: The built-in laws (`twip::ismc::ControllerKind::ALL`).
_ControllerName = Literal[
    "ismc", "smc", "super_twisting", "ismc_antiwindup", "state_feedback", "lqr"
]

#: What the environment observes, and its autoreset modes.
_Observe = Literal["state", "sensors"]
_AutoresetMode = Literal["none", "next_step", "same_step", "NextStep", "SameStep"]
_Objective = Literal["itse", "torque", "period", "disk"]
_Stop = Literal["converged", "budget", "infeasible"]

class _TuneResult(TypedDict):
    """What `tune` returns. ``stop`` says why the search stopped: ``"converged"`` (its best
    stood still over the last quarter of the generations), ``"budget"`` (still moving when the
    budget ran out; the design meets every goal), ``"infeasible"`` (no design tried meets the
    hard goals: ``scenario`` is None and ``infeasible`` says why, with the best one's
    numbers)."""

    stop: _Stop
    infeasible: Optional[str]
    scenario: Optional[str]
    controller: str
    kept: bool
    evaluations: int
    design: dict[str, float]
    held_out: dict[str, Any]
    front: dict[str, Any]

class _DesignBase(TypedDict):
    A: npt.NDArray[np.float64]
    B: npt.NDArray[np.float64]
    C: npt.NDArray[np.float64]
    K: npt.NDArray[np.float64]
    L1: npt.NDArray[np.float64]
    Aq: npt.NDArray[np.float64]
    Bq: npt.NDArray[np.float64]
    Lq: npt.NDArray[np.float64]
    Fy: npt.NDArray[np.float64]
    F1: npt.NDArray[np.float64]
    G: npt.NDArray[np.float64]
    GB_inv: npt.NDArray[np.float64]
    poles: npt.NDArray[np.complex128]
    observer_poles: npt.NDArray[np.complex128]

class _Design(_DesignBase, total=False):
    """What :func:`design` returns; `K_lqr` when the scenario has an `[lqr]` design."""

    K_lqr: npt.NDArray[np.float64]

@final
class Run:
    """One controller's run of a scenario, as ``twip run`` reports it.

    - `controller`: its name; `outcome`: as ``indices.csv`` writes it (``completed``,
      ``fell at t = …``, …); `completed`: upright and finite to the end;
    - `itse`, `itae`, `ise`, `iae`: ∫ t·e², ∫ t·|e|, ∫ e², ∫ |e| dt of x1, x3, x5 (shape (3,));
    - `settling_time`: the 2 % settling time of x1, x3, x5 [s], None where not settled;
    - `peak_torque`: peak |u| [N·m]; `effort`: ∫ |u|² dt; `chattering`: total variation of u a
      second [N·m/s]; `hf_share`: u's power above 10 Hz (None for a run too short to tell);
    - `reaching_time`: when the sliding variable reached its band [s], if it did;
    - `t_last`: the last sample's time [s];
    - `trace`: one numpy array per column of the CLI's trace file (``t``, ``x1``, …, and for a
      sampled run ``y1``, …, ``cmd_r``); empty with ``trace=False``.
    """

    controller: str
    outcome: str
    completed: bool
    itse: npt.NDArray[np.float64]
    itae: npt.NDArray[np.float64]
    ise: npt.NDArray[np.float64]
    iae: npt.NDArray[np.float64]
    settling_time: list[Optional[float]]
    peak_torque: float
    effort: float
    chattering: float
    hf_share: Optional[float]
    reaching_time: Optional[float]
    t_last: float
    trace: dict[str, npt.NDArray[np.float64]]

    def view(self) -> "twip.page.Page":
        """This run's animated page (``twip view``: the robot beside plots of x1, x3, x5 and the
        torques), a ``twip.Page`` that Jupyter shows inline; its ``html`` is the whole page. The
        robot is drawn with the paper's dimensions. Needs the trace (``trace=True``)."""

def run_scenario(
    source: _Source,
    controllers: Optional[Union[_ControllerName, list[_ControllerName]]] = None,
    trace: bool = True,
    every: Optional[int] = None,
) -> dict[str, Run]:
    """Runs the scenario `source` (a path, str or os.PathLike, or ``from_toml(text)``) for each
    controller (the scenario's own list by default), as ``twip run`` does: the same numbers, bit
    for bit. Returns ``{controller name: Run}``. ``trace=False`` keeps no trace; ``every=N``
    keeps every N-th row (default 1). A trace that would take more than half the memory
    available is refused before the run (keep fewer rows with `every`, or none)."""
def design(source: Optional[_Source] = None) -> _Design:
    """The design of the scenario `source` (the paper's without one): the matrices as 2-D
    arrays — `A`, `B`, `C` (the linearised plant), `K` (u = −K·x), `L1`, `Aq`, `Bq`, `Lq`,
    `Fy`, `F1` (the reduced-order observer, Eq. 65), `G` and `GB_inv` (the sliding surface),
    `K_lqr` when the scenario has LQR weights — and the poles `poles` (eig(A − B·K)) and
    `observer_poles` (eig(Aq)) as complex arrays."""

@final
class Robots:
    """N robots with their hardware (sampled command, delay, motors, sensors), stepped together
    in Rust with the torques you give them: the low-level API under the Gymnasium environments,
    with no episodes, rewards or resets of its own.

    `period` is the control period [s], `dt` the plant's step [s], `noise` the scenario's
    sensor noise σ [m, rad, rad], `torque_limit` the torque kind's limit [N·m] (None for none,
    and for the other kinds), `command_limit` the command's limit in `command_unit` (``"N·m"``,
    ``"V"`` or ``"rad/s"``, the unit `step` takes), and
    `params` the scenario's Table 1 parameters ``[(name, value)]`` in SI units (d, m_b, m_w,
    l, r, i1, i2, i3, j, j_v, g): what `reset`'s factors scale."""

    def __new__(cls, source: _Source, num_envs: int) -> "Robots":
        """`num_envs` robots of the scenario `source`, which must have a ``[sampling]`` table
        (its period is the control period); all at rest at the origin until `reset`."""
    @property
    def num_envs(self) -> int: ...
    @property
    def period(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def torque_limit(self) -> Optional[float]: ...
    @property
    def command_limit(self) -> Optional[float]: ...
    @property
    def command_unit(self) -> str: ...
    @property
    def params(self) -> list[tuple[str, float]]: ...
    @property
    def noise(self) -> list[float]: ...
    def reset(
        self,
        i: int,
        x0: npt.ArrayLike,
        factors: Optional[npt.ArrayLike] = None,
        stream: Optional[int] = None,
        delay: Optional[float] = None,
        noise: Optional[Sequence[float]] = None,
    ) -> npt.NDArray[np.float64]:
        """Puts robot `i` at state `x0` (6 values) with its Table 1 parameters scaled by
        `factors` (11 values in the order of `params`; all ones by default) and its sensor
        noise drawn from stream `stream` of the scenario's sensor seed. `delay` [s] replaces the
        scenario's delay for this robot (a whole number of dt, at most ten periods) and `noise`
        [m, rad, rad] its sensors' standard deviations. Returns the sensors' first reading y
        (3 values)."""
    def step(
        self, torques: npt.ArrayLike, read: bool = True
    ) -> tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]:
        """One control period of every robot, robot i commanding ``torques[i]`` = (T_L, T_R)
        [N·m] (clipped to the limit; NaN or ∞ refused, naming the robot). Returns
        ``(x, y, fallen, finite)``: the states after the period (N, 6), the sensors' readings
        of them (N, 3; zeros with ``read=False``, which draws no noise), whether
        |pitch| ≥ π/2, and whether the state stayed finite."""

def view(folder: Union[str, os.PathLike[str]],
         out: Optional[Union[str, os.PathLike[str]]] = None) -> pathlib.Path:
    """Writes the animated page of the runs under `folder` (what ``twip run`` or ``twip paper``
    wrote: a scenario folder, or the folder above several) to `out` (default
    ``folder/view.html``), atomically, as ``twip view`` does; returns its path. A sweep's folder
    gets each controller's share of runs held over the swept key. A folder without traces or a
    sweep raises ``twip.ArgumentError`` (a ``ValueError``), a missing one ``MissingFileError``,
    and an `out` that is one of the files read ``OutputError``."""

def sweep(
    source: _Source,
    set: Optional[Union[str, list[str]]] = None,
    monte_carlo: Optional[int] = None,
    spread: str = "uniform:0.1",
    seed: Optional[int] = None,
    perturb: Optional[Union[str, list[str]]] = None,
    controllers: Optional[Union[_ControllerName, list[_ControllerName]]] = None,
) -> dict[str, npt.NDArray[Any]]:
    """Runs a sweep of the scenario `source` as ``twip sweep`` does, without writing files, and
    returns its rows as ``{column: array}`` in the columns of ``sweep.csv`` (the same numbers,
    bit for bit): `point` and `sample` int64, `controller` and `outcome` str, `holds` bool, the
    rest float64 (NaN where the CSV cell is empty: no fall, not settled).

    `set`: axes ``"KEY=START:STOP:N"`` or ``"KEY=V1,V2,…"``; `monte_carlo`: samples per
    point; `spread`: ``"uniform:W"`` or ``"normal:SIGMA"``; `seed`: the samples' base seed;
    `perturb`: Table 1 names or key paths; `controllers`: names (the scenario's by default).
    The rows are kept in memory: a sweep whose rows would take more than half the memory
    available is refused before it runs (``twip sweep`` streams them to a file instead)."""

def identify(
    log: Union[_Source, Mapping[str, npt.ArrayLike], list[Union[_Source, Mapping[str, npt.ArrayLike]]]],
    scenario: _Source,
    free: Union[str, list[str]],
    validate: Optional[Union[_Source, Mapping[str, npt.ArrayLike], list[Union[_Source, Mapping[str, npt.ArrayLike]]]]] = None,
    horizon: Optional[float] = None,
    process_noise: Optional[float] = None,
    columns: Optional[str] = None,
    counts_per_rev: Optional[float] = None,
    noise: Optional[Mapping[str, float]] = None,
    bounds: Optional[str] = None,
    horizons: Optional[list[float]] = None,
    hold_out: Optional[float] = None,
    max_evaluations: Optional[int] = None,
) -> dict[str, Any]:
    """Fits the robot's own parameters to its log, as ``twip identify --json`` does, and
    returns that report as a dict: ``{"parameters": {"plant.l": {"value", "low", "high",
    "identifiable", "initial"[, "determined"]}, …}, "fit": {"y1", "y2", "y3"}, …}``, with
    ``"robot"``, the scenario file ``--out`` would write (TOML text).

    `log` (and `validate`) is a path or a mapping of the columns ``t, y1, y2, y3, cmd_l,
    cmd_r`` to 1-D arrays; `scenario` the robot's scenario; `free` the keys to fit (a list, or
    one string, comma-separated); `horizon` [s] and `process_noise` [N·m] as the CLI's flags
    (0.2 and 0.02 by default). `log` and `validate` may be lists of logs, fitted together;
    `columns`, `counts_per_rev`, `bounds` (text) and `horizons` are the CLI's `--columns`,
    `--counts-per-rev`, `--bounds` and `--horizons`, `noise` its `--noise` as a dict of σ by
    reading (docs/identify.md, "Your robot's own log"); `hold_out` the fraction of each log's
    rows, its last, held out of the fit and validated on (not with `validate`), and
    `max_evaluations` the fit's budget (200). The report has ``"validation"`` and
    ``"validation_prior"`` per reading and horizon."""

def tune(
    scenario: _Source,
    controller: Optional[_ControllerName] = None,
    *,
    objective: Optional[_Objective] = None,
    samples: Optional[int] = None,
    spread: Optional[float] = None,
    train_spread: Optional[float] = None,
    seed: Optional[int] = None,
    budget: Optional[int] = None,
    particles: Optional[int] = None,
    held_out: Optional[int] = None,
    max_variation: Optional[float] = None,
    max_hf: Optional[float] = None,
    min_disk: Optional[float] = None,
    min_delay: Optional[float] = None,
) -> _TuneResult:
    """Tunes `controller`'s design (``"ismc_antiwindup"`` by default) for the scenario's
    hardware as ``twip tune`` does, with the same defaults; the options are its flags. Returns
    a `_TuneResult` dict: ``"stop"`` and ``"infeasible"`` (why it stopped: a search that found no
    design meeting the hard goals returns, it does not raise), ``"scenario"`` (the TOML
    ``--out`` would write, None when infeasible), ``"controller"``, ``"design"``
    (the written design's values by name; empty when the untuned design was kept), ``"kept"``,
    ``"evaluations"``, ``"held_out"`` (the held-out table: ``"design"`` = ``["tuned",
    "untuned"]`` and one array per measure) and ``"front"`` (the trade-off front, one array
    per column of the ``--front`` CSV but ``controller``). The search releases the GIL."""

@final
class Balance:
    """The Gymnasium environments' core (``twip/envs.py``): a whole env step of N robots —
    actions to torques, the robots' period, observations, rewards, terminated and truncated,
    the autoresets with their episodes drawn in Rust — in one call.

    `period` is the env step (the scenario's control period [s]), `command_limit` the
    command's limit in `command_unit` (the motors' limit, 10 without one; the envs' own
    `torque_limit` attribute is it), `action_bound` the bound of an action (1 for the torque kind, whose action
    of 1 commands `command_limit`; `command_limit` for a DC motor or a speed loop, whose
    action is the command itself), `params` the
    scenario's Table 1 parameters, and `busy` the seconds `step` has spent in Rust, from the
    actions read to the results built as arrays (the rest of a step's time is Python's)."""

    def __new__(
        cls,
        source: _Source,
        num_envs: int,
        randomize: Optional[dict[str, float]] = None,
        observe: _Observe = "state",
        float32: bool = False,
        max_episode_steps: Optional[int] = None,
        autoreset: _AutoresetMode = "none",
    ) -> "Balance":
        """`num_envs` robots of the scenario `source` (which has ``[sampling]``). `randomize`:
        ``{name: w}`` spreads of Table 1 factors (1 + w·U(−1, 1), 0 ≤ w < 1), ``delay``: the
        largest delay [s] (uniform over the whole steps of dt up to it), ``noise``: the spread
        of the sensors' σ."""
    def seed(self, seeds: list[int]) -> None:
        """Seeds robot i's episode generator with ``seeds[i]`` (0 to 2**64 − 1)."""
    def reset(
        self, i: int, params: Optional[dict[str, Any]] = None
    ) -> tuple[npt.NDArray[np.floating[Any]], dict[str, Any]]:
        """Starts a new episode of robot `i` from its generator, with exact values from
        `params` (``{name: value}``, ``delay`` [s], ``noise`` [m, rad, rad]). Returns its first
        observation and its info: `factors` (on Table 1's parameters), `delay` [s] and `noise`
        [m, rad, rad]."""
    def reset_all(
        self, params: Optional[dict[str, Any]] = None
    ) -> tuple[npt.NDArray[np.floating[Any]], dict[str, Any]]:
        """Starts a new episode of every robot; returns the observations (N, width) and the
        info as the vector env reports it: `factors` (N, 11), `delay` (N,) [s] and `noise`
        (N, 3), each with its mask `_factors`, `_delay`, `_noise`."""
    def step(
        self, actions: npt.NDArray[np.floating[Any]]
    ) -> tuple[
        npt.NDArray[np.floating[Any]],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        Optional[tuple[npt.NDArray[np.floating[Any]], npt.NDArray[np.bool_]]],
    ]:
        """One env step of every robot, robot i taking ``actions[i]`` within ±action_bound
        (clipped), scaled to the command (×command_limit for the torque kind) and held over
        the period. Returns ``(obs, reward,
        terminated, truncated, final)``, `final` being ``(final_obs, mask)`` when same-step
        autoresets restarted episodes at this step and None otherwise. Refused before every
        robot has been reset once."""
    def state(self, i: int) -> list[float]:
        """Robot i's state x1..x6 (for drawing it)."""
    @property
    def num_envs(self) -> int: ...
    @property
    def period(self) -> float: ...
    @property
    def command_limit(self) -> float: ...
    @property
    def command_unit(self) -> str: ...
    @property
    def action_bound(self) -> float: ...
    @property
    def params(self) -> list[tuple[str, float]]: ...
    @property
    def busy(self) -> float: ...
