"""What the tests get from the Rust harness (tests/tests/python_gym.rs), which starts a real
`actor serve-env` on loopback and runs these files with the installed package."""

import os
from pathlib import Path


def address() -> str:
    """The service under test."""
    return os.environ["WINDFARM_ENV_ADDRESS"]


def env_config() -> Path:
    """The small environment config of the tests (tests/configs/gym_env.toml)."""
    return Path(os.environ["WINDFARM_TEST_ENV_CONFIG"])


def actor_binary() -> str:
    """The `actor` binary the service runs (for `actor episode`)."""
    return os.environ["WINDFARM_ACTOR_BIN"]


def box_cache() -> str:
    """The folder where the service caches its turbulence boxes (`actor episode` reads the same)."""
    return os.environ["WINDFARM_TEST_BOX_CACHE"]
