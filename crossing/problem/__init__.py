"""A planning problem as data: loaded from TOML, with ``--set KEY=VALUE`` overrides.

The package is split by concept:

- :mod:`crossing.problem.schema`: the key-schema language (:class:`~.schema.Key`) and
  the schemas of the sections;
- :mod:`crossing.problem.robot`: the ``[robot]`` section (which robot, its parameter
  keys);
- :mod:`crossing.problem.overrides`: ``--set KEY=VALUE`` parsing and application;
- :mod:`crossing.problem.problem`: :class:`Problem`, :func:`load_problem`,
  :func:`valid_keys` (the file format is documented there).
"""

from crossing.problem.overrides import parse_override
from crossing.problem.problem import Problem, load_problem, valid_keys
from crossing.problem.schema import METHODS, NLP_OBJECTIVES, NLP_PATHS, PATH_KINDS

__all__ = [
    "METHODS",
    "NLP_OBJECTIVES",
    "NLP_PATHS",
    "PATH_KINDS",
    "Problem",
    "load_problem",
    "parse_override",
    "valid_keys",
]
