"""Type stubs of the Rust extension `twip._twip`."""

import os
from typing import Any, Mapping, Optional, Union

import numpy as np
import numpy.typing as npt

#: A scenario: a path (str or os.PathLike) or TOML text.
Source = Union[str, os.PathLike[str]]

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
    source: Source,
    controllers: Optional[Union[str, list[str]]] = None,
    trace: bool = True,
    every: Optional[int] = None,
) -> dict[str, Run]: ...
def design(source: Optional[Source] = None) -> dict[str, npt.NDArray[np.generic]]: ...

class Robots:
    """N robots with their hardware, stepped together in Rust."""

    def __init__(self, source: Source, num_envs: int) -> None: ...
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
    def noise(self) -> tuple[float, float, float]: ...
    def reset(
        self,
        i: int,
        x0: npt.NDArray[np.float64],
        factors: Optional[npt.NDArray[np.float64]] = None,
        stream: Optional[int] = None,
        delay: Optional[float] = None,
        noise: Optional[list[float]] = None,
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
    source: Source,
    set: Optional[Union[str, list[str]]] = None,
    monte_carlo: Optional[int] = None,
    spread: str = "uniform:0.1",
    seed: Optional[int] = None,
    perturb: Optional[Union[str, list[str]]] = None,
    controllers: Optional[Union[str, list[str]]] = None,
) -> dict[str, npt.NDArray[Any]]: ...

def identify(
    log: Union[Source, Mapping[str, npt.ArrayLike]],
    scenario: Source,
    free: Union[str, list[str]],
    validate: Optional[Union[Source, Mapping[str, npt.ArrayLike]]] = None,
    horizon: Optional[float] = None,
    process_noise: Optional[float] = None,
) -> dict[str, Any]: ...

def tune(
    scenario: Source,
    controller: str = "ismc_antiwindup",
    *,
    objective: Optional[str] = None,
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

class Balance:
    """The Gymnasium environments' core: a whole env step of N robots in one call."""

    def __init__(
        self,
        source: Source,
        num_envs: int,
        randomize: Optional[dict[str, float]] = None,
        observe: str = "state",
        float32: bool = False,
        max_episode_steps: Optional[int] = None,
        autoreset: str = "none",
    ) -> None: ...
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
    def state(self, i: int) -> tuple[float, float, float, float, float, float]: ...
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
