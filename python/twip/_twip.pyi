"""Type stubs of the Rust extension `twip._twip`."""

__all__ = [
    "Balance", "Robots", "Run", "ScenarioText", "design", "from_toml", "identify",
    "run_scenario", "sweep", "tune",
]

import os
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

def from_toml(text: str, name: str = "<text>") -> ScenarioText: ...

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
    """One controller's run of a scenario."""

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

def run_scenario(
    source: _Source,
    controllers: Optional[Union[_ControllerName, list[_ControllerName]]] = None,
    trace: bool = True,
    every: Optional[int] = None,
) -> dict[str, Run]: ...
def design(source: Optional[_Source] = None) -> _Design: ...

@final
class Robots:
    """N robots with their hardware, stepped together in Rust."""

    def __new__(cls, source: _Source, num_envs: int) -> "Robots": ...
    @property
    def num_envs(self) -> int: ...
    @property
    def period(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def torque_limit(self) -> Optional[float]: ...
    @property
    def params(self) -> list[tuple[str, float]]: ...
    @property
    def noise(self) -> list[float]: ...
    def reset(
        self,
        i: int,
        x0: npt.NDArray[np.float64],
        factors: Optional[npt.NDArray[np.float64]] = None,
        stream: Optional[int] = None,
        delay: Optional[float] = None,
        noise: Optional[Sequence[float]] = None,
    ) -> npt.NDArray[np.float64]: ...
    def step(
        self, torques: npt.NDArray[np.float64], read: bool = True
    ) -> tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]: ...

def sweep(
    source: _Source,
    set: Optional[Union[str, list[str]]] = None,
    monte_carlo: Optional[int] = None,
    spread: str = "uniform:0.1",
    seed: Optional[int] = None,
    perturb: Optional[Union[str, list[str]]] = None,
    controllers: Optional[Union[_ControllerName, list[_ControllerName]]] = None,
) -> dict[str, npt.NDArray[Any]]: ...

def identify(
    log: Union[_Source, Mapping[str, npt.ArrayLike]],
    scenario: _Source,
    free: Union[str, list[str]],
    validate: Optional[Union[_Source, Mapping[str, npt.ArrayLike]]] = None,
    horizon: Optional[float] = None,
    process_noise: Optional[float] = None,
) -> dict[str, Any]: ...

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
) -> dict[str, Any]: ...

@final
class Balance:
    """The Gymnasium environments' core: a whole env step of N robots in one call."""

    def __new__(
        cls,
        source: _Source,
        num_envs: int,
        randomize: Optional[dict[str, float]] = None,
        observe: _Observe = "state",
        float32: bool = False,
        max_episode_steps: Optional[int] = None,
        autoreset: _AutoresetMode = "none",
    ) -> "Balance": ...
    def seed(self, seeds: list[int]) -> None: ...
    def reset(
        self, i: int, params: Optional[dict[str, Any]] = None
    ) -> tuple[npt.NDArray[np.floating[Any]], dict[str, Any]]: ...
    def reset_all(
        self, params: Optional[dict[str, Any]] = None
    ) -> tuple[npt.NDArray[np.floating[Any]], dict[str, Any]]: ...
    def step(
        self, actions: npt.NDArray[np.floating[Any]]
    ) -> tuple[
        npt.NDArray[np.floating[Any]],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        Optional[tuple[npt.NDArray[np.floating[Any]], npt.NDArray[np.bool_]]],
    ]: ...
    def state(self, i: int) -> list[float]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def period(self) -> float: ...
    @property
    def torque_limit(self) -> float: ...
    @property
    def params(self) -> list[tuple[str, float]]: ...
    @property
    def busy(self) -> float: ...
