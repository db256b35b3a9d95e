"""Planning: a PRM of certified collision-free edges, queried for target visibility (§IV).

- :mod:`.roadmap`: :class:`Roadmap` (build, save/load, plan, commit of lazy edges);
- :mod:`.query`: :class:`Query`, one query searched on an overlay of the graph;
- :mod:`.lazy`: ``replan="lazy"`` (the default) and its :class:`LazyOptions`; with
  :mod:`.search` (the seeing mask, the verdict cache, A*), :mod:`.dynamic` (dynamic
  sampling) and :mod:`.shortcut`;
- :mod:`.view_sampler`: ``sampler="view"``;
- :mod:`.results`: :class:`BuildStats`, :class:`PlanResult`, :class:`EdgeVerdict`,
  :class:`EdgeCollision`;
- :mod:`.protocols`: what the planner needs of checkers and samplers;
- :mod:`.samplers`, :mod:`.graph`, :mod:`.parallel`, :mod:`.storage`, :mod:`.sync`:
  vertices, edges, edge certification on workers, files, the graph's lock.
"""

from dvc_pin.planning.lazy import LazyOptions
from dvc_pin.planning.parallel import SerialExecutor
from dvc_pin.planning.query import Query
from dvc_pin.planning.results import BuildStats, EdgeCollision, EdgeVerdict, PlanResult
from dvc_pin.planning.roadmap import Roadmap

__all__ = [
    "BuildStats",
    "EdgeCollision",
    "EdgeVerdict",
    "LazyOptions",
    "PlanResult",
    "Query",
    "Roadmap",
    "SerialExecutor",
]
