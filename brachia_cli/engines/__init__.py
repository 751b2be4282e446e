"""Physics engines behind one batched interface (see :mod:`brachia_cli.engines.base`)."""

from brachia_cli.engines.base import ContactConfig, Engine, EngineConfig, EngineState
from brachia_cli.engines.registry import make_engine

__all__ = ["ContactConfig", "Engine", "EngineConfig", "EngineState", "make_engine"]
