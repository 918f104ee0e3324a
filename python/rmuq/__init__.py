"""rmuq from Python: run Monte Carlo uncertainty studies on an rmuq server.

    import rmuq
    result = rmuq.run({"samples": 50, "uncertainty": {"model": "compare"}}, server="127.0.0.1:50051")
    result.t                                  # time of each step, s
    result.series["random_matrix"].mean("e_x")  # mean position error per step, m

See docs/python.md.
"""

from .client import STATISTICS, Client, Result, SeriesResult, StudyError, run
from .study import load

__all__ = ["Client", "Result", "SeriesResult", "StudyError", "STATISTICS", "load", "run"]
