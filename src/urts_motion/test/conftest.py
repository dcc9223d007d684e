import sys
from pathlib import Path

import pytest

# The pybullet harness module lives beside the tests.
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def walking_model():
    from urts_motion.core.walking import WalkingModel

    return WalkingModel()
