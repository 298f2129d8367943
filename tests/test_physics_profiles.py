"""Physics profiles: `envs.make(name, physics=...)`, the fast profiles' exclusions against the
committed contact census, and the Config field that selects a profile. No program compiles."""
import json
from pathlib import Path

import pytest

import envs
from envs.mujoco_base import load_model

CENSUS = sorted(Path(__file__).parents[1].glob("benchmarks/results/contact_census/*/contact_census.json"))


def _pairs(model):
    from benchmarks.contact_census import candidate_pairs

    return candidate_pairs(model)


def test_exclude_removes_exactly_that_body_pair():
    full = _pairs(load_model("hopper.xml"))
    cut = _pairs(load_model("hopper.xml", (("torso", "foot"),)))
    m = load_model("hopper.xml")
    torso, foot = (m.body(n).id for n in ("torso", "foot"))
    assert set(full) - set(cut) == {tuple(sorted((torso, foot)))}
    assert len(full) == len(cut) + 1


def test_exclude_of_an_unknown_body_names_it():
    with pytest.raises(ValueError, match="'tail'.*no such body in hopper.xml"):
        load_model("hopper.xml", (("torso", "tail"),))


def test_bad_physics_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="physics='quick'; choose from faithful, fast"):
        envs.make("hopper", physics="quick")
    with pytest.raises(ValueError, match="physics='quick'; choose from faithful, fast"):
        envs.check_physics("hopper", "quick")


def test_a_task_without_a_fast_profile_says_so():
    assert not envs.fast_profile("cartpole") and not envs.fast_profile("brax_hopper")
    with pytest.raises(ValueError, match="cartpole has no 'fast' physics profile"):
        envs.check_physics("cartpole", "fast")


def test_config_physics_is_validated_before_anything_builds():
    from ppo_jax import Config

    with pytest.raises(ValueError, match="physics='exact'"):
        Config(env="hopper", physics="exact").validate()
    assert Config(env="hopper").validate().physics == "faithful"


def test_faithful_is_the_default_and_unchanged():
    task = envs.make("hopper").env
    assert task.physics == "faithful"
    assert task.mj_model.nexclude == load_model("hopper.xml").nexclude == 0


@pytest.mark.skipif(not CENSUS, reason="no committed contact census")
def test_fast_profiles_exclude_only_pairs_the_census_never_saw_touch():
    census = json.loads(CENSUS[-1].read_text())
    fast = [n for n in envs.names() if n in census and envs.fast_profile(n)]
    for name in fast:
        never = {frozenset((p["body1"], p["body2"])) for p in census[name]["pairs"] if not any(p["steps"].values())}
        task = envs.make(name, physics="fast").env
        excluded = {frozenset(pair) for pair in type(task).fast.exclude}
        assert excluded <= never, f"{name}: excludes pairs the census saw touch: {excluded - never}"
