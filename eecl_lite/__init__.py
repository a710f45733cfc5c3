"""eecl_lite: TD3 and the EECL novelty bonus, small and exact."""

from eecl_lite import methods, tasks  # noqa: F401  (register every method and task before any config is built)
from eecl_lite.config import ConfigError, EECLConfig, RunConfig, TD3Config
from eecl_lite.eecl import EECL
from eecl_lite.methods.rnd import RND
from eecl_lite.replay_buffer import ReplayBuffer
from eecl_lite.td3 import TD3

__version__ = "0.1.0"
__all__ = ["EECL", "RND", "TD3", "ReplayBuffer", "TD3Config", "EECLConfig", "RunConfig", "ConfigError", "__version__"]
