"""The arena: every balancing law through the same protocol on the same robots, scored for
robustness (docs/arena.md).

- :mod:`.protocol`: the run, the one definition of success, the full and quick sizes;
- :mod:`.kinds`: the perturbation kinds and their grids;
- :mod:`.runs`: the runs of the nominal starts and of each grid point;
- :mod:`.nominal`: the largest recovered tilt and the nominal metrics;
- :mod:`.tuning`: the same tuning budget for every law;
- :mod:`.cost`: the control step's time in Python and in C;
- :mod:`.entrants`: the built-in laws (name -> design function);
- :mod:`.plugins`: a user's law from a file, guarded;
- :mod:`.store`, :mod:`.run`: the units of work, stored as they finish, and the entries.
"""

from twr.arena.entrants import ENTRANTS, Entrant, Tunable
from twr.arena.protocol import FULL, QUICK, SUCCESS_RULE, Sizes, sizes
from twr.arena.run import SCORE_RULE, Contender, entry_line, run_arena

__all__ = [
    "ENTRANTS",
    "Entrant",
    "Tunable",
    "FULL",
    "QUICK",
    "SUCCESS_RULE",
    "SCORE_RULE",
    "Sizes",
    "sizes",
    "Contender",
    "run_arena",
    "entry_line",
]
