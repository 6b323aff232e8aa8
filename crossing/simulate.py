"""Former home of the simulator, now the package :mod:`crossing.sim` (kept for importers).

``from crossing.simulate import simulate, SimulationResult, ...`` keeps working: every
public name of :mod:`crossing.sim` is re-exported here.
"""

import crossing.sim as _sim
from crossing.sim import *  # noqa: F403 - the re-export is this module's whole purpose

__all__ = list(_sim.__all__)
