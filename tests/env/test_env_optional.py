"""swarmcomm and its batched engine import without PettingZoo and Gymnasium; the wrappers then
say what to install."""

import subprocess
import sys

CODE = r"""
import sys
sys.modules["pettingzoo"] = None  # as if not installed: importing them raises ImportError
sys.modules["gymnasium"] = None
import swarmcomm
from swarmcomm.env import SwarmCore, resolve_config
core = SwarmCore(resolve_config("flock", "metric", {"N": 5, "steps": 2}), 1)
assert core.reset([0]).shape == (1, 5, core.obs_dim)
try:
    from swarmcomm.env import SwarmEnv
except ImportError as err:
    assert "swarmcomm[rl]" in str(err), err
else:
    raise AssertionError("SwarmEnv imported without gymnasium")
print("ok")
"""


def test_imports_without_the_rl_extra():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
