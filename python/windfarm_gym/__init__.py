"""Python access to the windfarm-rl project.

* :class:`WindFarmEnv`: the wind-farm environment of an `actor serve-env` service as a
  gymnasium environment, registered as ``WindFarm-v0`` (``gymnasium.make("WindFarm-v0",
  address="127.0.0.1:50052")``).
* :class:`WindFarmVectorEnv`: K such environments stepped in one call.
* :class:`ExternalSimulator`: the other direction, a base class for a simulator of your own that
  feeds a training run of the project's learner.
* :class:`ServiceError`: a call the service refused, with its gRPC code and the service's message.

The gRPC stubs are generated from the project's .proto files at first import.
"""

from gymnasium.envs.registration import register, registry

from .connection import ServiceError
from .env import WindFarmEnv
from .external import ExternalSimulator, Task
from .vector import WindFarmVectorEnv

__all__ = ["ExternalSimulator", "ServiceError", "Task", "WindFarmEnv", "WindFarmVectorEnv"]

ENV_ID = "WindFarm-v0"
"""The gymnasium id of :class:`WindFarmEnv`."""

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="windfarm_gym.env:WindFarmEnv", vector_entry_point="windfarm_gym.vector:WindFarmVectorEnv")
