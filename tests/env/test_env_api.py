"""The environments pass PettingZoo's and Gymnasium's API checks; the vector environment
behaves as Gymnasium's own SyncVectorEnv over single trials, autoreset included."""

import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402
from pettingzoo.test import parallel_api_test  # noqa: E402

from swarmcomm.env import SwarmEnv, SwarmParallelEnv, SwarmVectorEnv  # noqa: E402
from swarmcomm.errors import ConfigError  # noqa: E402

SMALL = {"N": 6, "steps": 8}


@pytest.mark.parametrize("task,model,action", [
    ("follow", "visual", "weight"), ("avoid", "metric", "turn"),
    ("goal+follow", "topological", "weight")])
def test_parallel_api(task, model, action):
    env = SwarmParallelEnv(task, model=model, config=SMALL, action=action)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the test's own warnings (a live agent without obs ...)
        parallel_api_test(env, num_cycles=20)
    assert env.state().shape == env.state_space.shape


@pytest.mark.parametrize("task,action", [("goal", "weight"), ("rally", "turn"),
                                         ("targets", "weight")])
def test_gymnasium_check_env(task, action):
    env = SwarmEnv(task, config=SMALL, action=action)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env reports its findings as warnings
        check_env(env, skip_render_check=True)


def test_episode_truncates_with_the_metrics():
    env = SwarmParallelEnv("goal", config=SMALL)
    obs, _ = env.reset(seed=3)
    for t in range(SMALL["steps"]):
        obs, rew, term, trunc, infos = env.step({a: np.array([0.5]) for a in env.agents})
        assert not any(term.values())
        assert all(trunc.values()) == (t == SMALL["steps"] - 1)
    assert env.agents == []
    assert {"PR", "L", "D"} <= set(infos["agent_0"]["metrics"])
    with pytest.raises(ConfigError, match="episode is over"):
        env.step({})


def test_missing_action_is_named():
    env = SwarmParallelEnv("flock", config=SMALL)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="agent_5"):
        env.step({a: np.array([0.5]) for a in env.agents[:5]})


def test_vector_env_spaces():
    envs = SwarmVectorEnv("avoid", num_envs=3, config=SMALL)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space == batch_space(envs.single_observation_space, 3)
    assert envs.action_space == batch_space(envs.single_action_space, 3)
    obs, _ = envs.reset(seed=1)
    assert obs in envs.observation_space
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert obs in envs.observation_space
    assert rew.shape == term.shape == trunc.shape == (3,)
    assert info["rewards"].shape == (3, SMALL["N"])


def test_vector_env_matches_sync_vector_env_across_autoreset():
    """The batched environment equals Gymnasium's reference vectorisation of single trials,
    step by step, through two episodes (next-step autoreset, episode seeds)."""
    kw = dict(config={"N": 7, "steps": 4}, action="turn")
    ours = SwarmVectorEnv("goal", num_envs=3, **kw)
    ref = SyncVectorEnv([lambda: SwarmEnv("goal", **kw) for _ in range(3)])
    o1, _ = ours.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    starts = []
    for t in range(11):
        a = rng.uniform(-1, 1, (3, 7)).astype(np.float32)
        s1, s2 = ours.step(a), ref.step(a)
        for x, y in zip(s1[:4], s2[:4]):
            np.testing.assert_array_equal(x, y)
        if t in (4, 9):  # the step after a truncation: the next episode's first observation
            assert not s1[3].any() and not s1[1].any()
            starts.append(s1[0])
        assert s1[3].all() == (t in (3, 8))
    assert not np.array_equal(starts[0], o1)  # the next episode is a new trial
    assert not np.array_equal(starts[0], starts[1])
    # A seeded reset starts the first episode again.
    again, _ = ours.reset(seed=11)
    np.testing.assert_array_equal(again, o1)


def test_vector_partial_reset_is_refused():
    envs = SwarmVectorEnv("flock", num_envs=2, config=SMALL)
    with pytest.raises(ConfigError, match="reset_mask"):
        envs.reset(seed=0, options={"reset_mask": np.array([True, False])})
