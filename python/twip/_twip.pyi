"""Type stubs of the Rust extension `twip._twip`."""

from typing import Optional

import numpy as np
import numpy.typing as npt

class Error(ValueError):
    """An error of twip: bad input, with which file, key or parameter and why."""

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
    source: str, controllers: Optional[list[str]] = None, trace: bool = True, every: int = 1
) -> dict[str, Run]: ...
def design(source: Optional[str] = None) -> dict[str, npt.NDArray[np.generic]]: ...

class Robots:
    """N robots with their hardware, stepped together in Rust."""

    def __init__(self, source: str, num_envs: int) -> None: ...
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
        stream: int = 0,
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
