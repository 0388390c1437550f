"""The Gymnasium environments: checker-clean spaces, an expert episode that is the CLI's
run, a native vector env that equals N single envs, reproducible resets, bad actions."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import marine_pbc.envs  # noqa: E402, F401  (registers the ids)
from marine_pbc.analysis.compare import run_metrics  # noqa: E402
from marine_pbc.envs.expert import ExpertPolicy  # noqa: E402
from marine_pbc.envs.record import RecordEpisode  # noqa: E402
from marine_pbc.errors import ControllerError  # noqa: E402
from marine_pbc.runner import run_scenario  # noqa: E402

METRICS_RTOL = 1e-12
"""Expert episode vs the CLI run of the same scenario: the same arithmetic except the
action's normalisation (τ/τ_max · τ_max, one rounding per entry) and numpy vs C
allocation, so the metrics agree to round-off (measured ~1e-15 relative)."""

SHORT_S = 3.0
"""Episode length of the cheap tests [s] (30 steps at 10 Hz)."""


@pytest.mark.parametrize(("env_id", "kwargs"), [
    ("marine_pbc/PaperCircle-v0", {"duration": SHORT_S}),
    ("marine_pbc/BlueROV2StationKeeping-v0", {"duration": SHORT_S}),
    ("marine_pbc/Scenario-v0", {"scenario": "helix_6dof", "thrust_bound": 50.0,
                                "duration": SHORT_S, "previous_action": True}),
])
def test_check_env_is_clean(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


def test_unknown_id_is_one_clear_error():
    with pytest.raises(gym.error.Error, match="PaperSquare.*Did you mean: `PaperCircle`"):
        gym.make("marine_pbc/PaperSquare-v0")


@pytest.mark.parametrize("action", ["tau", "thrusters"])
def test_expert_episode_is_the_cli_run(action):
    """IDA-PBC as the expert on the environment's sampled loop gives the metrics of the
    scenario run by marine-pbc run with the same sampled loop."""
    env = gym.make("marine_pbc/PaperCircle-v0", action=action, duration=20.0)
    base = env.unwrapped
    expert = ExpertPolicy(env)
    obs, info = env.reset(seed=base.scenario.seed)
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(expert.tau_action(info))
        assert base.observation_space.contains(obs)
        done = terminated or truncated
    assert truncated and not terminated
    got = base.finish(expert.tau_action(info)).record
    want = run_scenario(base.scenario).record
    m_got, m_want = run_metrics(got, base.scenario), run_metrics(want, base.scenario)
    for key in ("rms_position_m", "max_position_m", "rms_heading_deg", "final_position_m",
                "effort_N2s"):
        assert m_got[key] == pytest.approx(m_want[key], rel=METRICS_RTOL, abs=1e-15), key


def test_reset_with_a_seed_is_reproducible_and_seeds_differ():
    env = gym.make("marine_pbc/PaperCircle-v0", duration=SHORT_S,
                   initial_noise={"position": 0.5, "heading_deg": 10.0})

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(10):
            out.append(env.step(np.full(4, 0.1, dtype=np.float32))[0])
        return np.array(out)

    a, b, c = episode(4), episode(4), episode(5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("action", [np.zeros(3), np.array([0.0, np.nan, 0.0, 0.0])])
def test_bad_actions_are_one_error(action):
    env = gym.make("marine_pbc/PaperCircle-v0", duration=SHORT_S)
    env.reset(seed=0)
    with pytest.raises(ControllerError, match="action: got"):
        env.unwrapped.step(action)


def test_vector_env_equals_single_envs():
    n = 3
    venv = gym.make_vec("marine_pbc/PaperCircle-v0", num_envs=n,
                        vectorization_mode="vector_entry_point", duration=SHORT_S)
    singles = [gym.make("marine_pbc/PaperCircle-v0", duration=SHORT_S) for _ in range(n)]
    rng = np.random.default_rng(0)
    vobs, _ = venv.reset(seed=10)
    sobs = [env.reset(seed=10 + i)[0] for i, env in enumerate(singles)]
    assert np.array_equal(vobs, np.stack(sobs))
    for _ in range(int(SHORT_S * 10)):
        actions = rng.uniform(-0.3, 0.3, (n, 4)).astype(np.float32)
        vobs, vrew, vterm, vtrunc, _ = venv.step(actions)
        outs = [env.step(actions[i]) for i, env in enumerate(singles)]
        assert np.array_equal(vobs, np.stack([o[0] for o in outs]))
        assert np.array_equal(vrew, np.array([o[1] for o in outs]))
        assert np.array_equal(vtrunc, np.array([o[3] for o in outs]))
    assert vtrunc.all()
    vobs, vrew, *_ = venv.step(np.zeros((n, 4), dtype=np.float32))  # NEXT_STEP autoreset
    assert np.array_equal(vrew, np.zeros(n))
    venv.close()


def test_record_episode_writes_a_single_run_recording(tmp_path):
    from marine_pbc.io.recording import read_recording

    env = RecordEpisode(gym.make("marine_pbc/PaperCircle-v0", duration=1.0), tmp_path)
    env.reset(seed=1)
    done = False
    while not done:
        *_, terminated, truncated, _ = env.step(np.zeros(4, dtype=np.float32))
        done = terminated or truncated
    (path,) = env.written
    assert path.name == "paper_circle-episode-0.rrd"
    rec = read_recording(path)
    assert len(rec.t) == 101 and rec.t[-1] == pytest.approx(1.0)
    assert "paper_circle" in rec.scenario_text


def test_expert_of_another_controller_type_is_its_cli_run():
    """ExpertPolicy(env, controller="pid") on the BlueROV2 in its current (6 DOF, T200s,
    saturate allocation) reproduces ``marine-pbc run --controller pid`` of the same sampled
    scenario (τ actions with a bound no command reaches, so nothing is clipped)."""
    from marine_pbc.envs.env import load_env_scenario

    env = gym.make("marine_pbc/BlueROV2StationKeeping-v0", action="tau", tau_bound=1e4,
                   duration=15.0)
    base = env.unwrapped
    expert = ExpertPolicy(env, controller="pid")
    assert expert.name == "pid"
    obs, info = env.reset(seed=base.scenario.seed)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert.tau_action(info))
        done = terminated or truncated
    got = base.finish(expert.tau_action(info)).record
    sc = load_env_scenario("bluerov2_station_keeping_current", None, None, 15.0,
                           controller="pid")
    want = run_scenario(sc).record
    m_got, m_want = run_metrics(got, sc), run_metrics(want, sc)
    for key in ("rms_position_m", "max_position_m", "rms_heading_deg", "effort_N2s"):
        assert m_got[key] == pytest.approx(m_want[key], rel=METRICS_RTOL, abs=1e-15), key
