"""Planning: a PRM of certified collision-free edges, queried for target visibility (§IV)."""

from dvc_pin.planning.roadmap import (
    BuildStats,
    EdgeCollision,
    EdgeVerdict,
    PlanResult,
    Roadmap,
    SerialExecutor,
)

__all__ = ["BuildStats", "EdgeCollision", "EdgeVerdict", "PlanResult", "Roadmap", "SerialExecutor"]
