"""The paper's experiments, one module each, sharing :mod:`.common`.

Each module has ``run(quick=False, seed=0) -> ExperimentResult``; :mod:`.report` runs them
all and writes ``report.md`` with the tables, figures and previews (``ipoa paper``).
"""

from . import ip_count, multiple_obstacles, off_path, single_obstacle, styles
from .common import ExperimentResult, Table

EXPERIMENTS = {
    "exp1": single_obstacle,
    "exp2": multiple_obstacles,
    "exp3": off_path,
    "exp4": ip_count,
    "styles": styles,
}
"""The experiments in report order."""

__all__ = ["EXPERIMENTS", "ExperimentResult", "Table", "single_obstacle", "multiple_obstacles", "off_path", "ip_count", "styles"]
