"""Preference-based global optimisation (GLISp / C-GLISp) in Rust (the `glis` crate), with an
ask/tell interface and a resumable JSON state (the file `copaint pbo` reads and writes)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
STATE_FORMAT_VERSION: int

Path = Union[str, "PathLike[str]"]
Pref = Union[str, int]
""""better" | "same" | "worse" (the candidate compared with the incumbent) or -1 / 0 / 1."""

class GlispError(ValueError):
    """A rejection by glis; the message is the Rust one."""

class GLISp:
    """GLISp / C-GLISp optimiser. bounds = (lower, upper); settings by their glis names:
    budget (N = 15), initial (N-bar, default 2n), delta_e (0.5), seed (0), epsilon, lambda,
    sigma, rbf, recalibrate, threads, pso, linear, ...; restart_from_dim (default 4): from
    that many dimensions on the coordinate restart is used unless restart or diversify is
    given; restart_from_dim=None keeps the paper's configuration in every dimension."""

    def __init__(
        self,
        bounds: Tuple[Sequence[float], Sequence[float]],
        names: Optional[Sequence[str]] = None,
        **settings: Any,
    ) -> None: ...
    def ask(self) -> npt.NDArray[np.float64]:
        """The candidate to test next (the same one again until tell)."""
    def tell(self, pref: Pref, feasible: bool = True, satisfactory: bool = True) -> None:
        """Answers the pending query; on error nothing changes."""
    def initialize(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The reference package's start: (xbest, x) = (incumbent, first candidate)."""
    def update(
        self, pref: Pref, feasible: bool = True, satisfactory: bool = True
    ) -> npt.NDArray[np.float64]:
        """tell(), then the next candidate (the best once the budget is used up)."""
    def mark_incumbent_infeasible(self) -> None:
        """Labels theta_1 infeasible while the first query is pending."""
    @property
    def incumbent(self) -> Optional[npt.NDArray[np.float64]]:
        """The pending query's incumbent (None when nothing is pending)."""
    @property
    def iteration(self) -> int:
        """Number of the pending (or next) candidate, 2..=N."""
    @property
    def phase(self) -> Optional[str]:
        """"initial" | "active" for the pending candidate (None when nothing is pending)."""
    @property
    def recalibrations(self) -> List[Dict[str, Any]]:
        """The recalibrations of epsilon so far."""
    @property
    def best(self) -> Optional[npt.NDArray[np.float64]]:
        """theta*, the best tested parameters."""
    @property
    def xbest(self) -> Optional[npt.NDArray[np.float64]]:
        """theta*, as the reference package names it."""
    @property
    def is_done(self) -> bool: ...
    @property
    def is_pending(self) -> bool: ...
    @property
    def names(self) -> List[str]: ...
    @property
    def samples(self) -> npt.NDArray[np.float64]:
        """Tested parameter sets (k, n)."""
    @property
    def history(self) -> List[Dict[str, Any]]:
        """Answered queries with the best after each."""
    @property
    def settings(self) -> Dict[str, Any]: ...
    @property
    def epsilon(self) -> float: ...
    def to_json(self) -> str:
        """{"format_version": 1, "names": [...], "glis": <state>}: the copaint pbo state file."""
    @staticmethod
    def from_json(text: str) -> "GLISp":
        """Restores from to_json's text (or a bare glis state)."""
    def save(self, path: Path) -> None: ...
    @staticmethod
    def load(path: Path) -> "GLISp": ...
    def minimize(
        self, f: Callable[[npt.NDArray[np.float64]], float], tol: float = 1e-4
    ) -> Tuple[npt.NDArray[np.float64], float]:
        """Runs the rest of the budget on synthetic preferences from f (lower is better);
        returns (xbest, f(xbest))."""

def minimize(
    f: Callable[[npt.NDArray[np.float64]], float],
    bounds: Tuple[Sequence[float], Sequence[float]],
    tol: float = 1e-4,
    **settings: Any,
) -> Tuple[npt.NDArray[np.float64], float]:
    """GLISp(bounds, **settings).minimize(f, tol)."""
