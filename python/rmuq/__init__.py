"""rmuq from Python: Monte Carlo uncertainty studies of robot dynamics, in this process or on a server.

    import rmuq
    result = rmuq.run({"samples": 50, "uncertainty": {"model": "compare"}})
    result.t                                          # time of each step, s (ndarray)
    result.series["random_matrix"].stats["e_x"]["mean"]  # mean position error per step, m

    batch = rmuq.evaluate("study.toml", designs=[{"task.kp": 20}, {"task.kp": 25}])
    batch[0].series["random_matrix"].e_x_mean_integral

    with rmuq.Client("unix:///run/user/1000/rmuq/rmuq.sock") as client:   # None: the local socket
        same = client.run({"samples": 50, "uncertainty": {"model": "compare"}})
        again = client.evaluate("study.toml", designs=[{"task.kp": 20}, {"task.kp": 25}])

See docs/python.md.
"""

from . import _native
from .client import DEFAULT_SERVER, Client
from .errors import EngineError, InvalidStudy, StudyError
from .local import Difference, Evaluation, evaluate, run, validate
from .record import STATES, StudyInfo
from .result import OVER, STATISTICS, Result, Schedule, SeriesFigures, SeriesResult
from .study import load

__version__: str = _native.__version__

__all__ = [
    "DEFAULT_SERVER",
    "OVER",
    "STATES",
    "STATISTICS",
    "Client",
    "Difference",
    "EngineError",
    "Evaluation",
    "InvalidStudy",
    "Result",
    "Schedule",
    "SeriesFigures",
    "SeriesResult",
    "StudyError",
    "StudyInfo",
    "evaluate",
    "load",
    "run",
    "validate",
    "__version__",
]
